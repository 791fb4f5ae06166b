"""Real-number ranges, checked in one place: by the scenario schema (as pydantic field
bounds) and by the constructors that take the same values (contacts, actuators, geoms, gains),
so that a value the schema accepts is one the constructor accepts and the other way round.

A :class:`Real` is a finite real number with optional bounds (``gt``, ``ge``, ``lt``,
``le``). :meth:`Real.problem` says what is wrong with a value (None: nothing),
:meth:`Real.check` raises a :class:`~mptc.errors.ConfigurationError` (or the error given)
naming the quantity, and :meth:`Real.field` is the same range as a pydantic ``Field`` for
the schema. This module imports no pydantic (the library runs without the ``cli`` extra).

The named ranges below are those of keys that a constructor also takes; the schema and the
constructor both use the constant, so that they cannot disagree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Real as _RealNumber
from typing import Any

from mptc.errors import ConfigurationError, MptcError


@dataclass(frozen=True)
class Real:
    """A finite real number within optional bounds; ``unit`` is named in messages."""

    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    unit: str = ""

    @property
    def bounds(self) -> dict[str, float]:
        """The bounds that are set, as pydantic's ``Field`` keywords (``{"gt": 0}``)."""
        given = {"gt": self.gt, "ge": self.ge, "lt": self.lt, "le": self.le}
        return {k: v for k, v in given.items() if v is not None}

    def describe(self) -> str:
        """The range in words: ``a finite number > 0 and <= 1 [s]``."""
        ops = {"gt": ">", "ge": ">=", "lt": "<", "le": "<="}
        parts = [f"{ops[k]} {v:g}" for k, v in self.bounds.items()]
        text = "a finite number" + (" " + " and ".join(parts) if parts else "")
        return f"{text} [{self.unit}]" if self.unit else text

    def contains(self, value: float) -> bool:
        """Whether the real number ``value`` is finite and within the bounds."""
        x = float(value)
        return (
            math.isfinite(x)
            and (self.gt is None or x > self.gt)
            and (self.ge is None or x >= self.ge)
            and (self.lt is None or x < self.lt)
            and (self.le is None or x <= self.le)
        )

    def problem(self, value: object) -> str | None:
        """What is wrong with ``value`` (``must be a number``, ``must be a finite number >
        0``), None when it is a real number in the range (bool is not a number here)."""
        if isinstance(value, bool) or not isinstance(value, _RealNumber):
            return "must be a number"
        if not self.contains(float(value)):
            return f"must be {self.describe()}"
        return None

    def check(self, value: object, what: str, error: type[MptcError] = ConfigurationError) -> float:
        """``value`` as a float, else ``error("<what> must be ..., got <value>")``."""
        problem = self.problem(value)
        if problem is not None:
            kind = "" if isinstance(value, _RealNumber) else f" ({type(value).__name__})"
            raise error(f"{what} {problem}, got {value!r}{kind}")
        return float(value)  # type: ignore[arg-type]

    def field(self, default: Any = ..., **kwargs: Any) -> Any:
        """A pydantic ``Field`` with this range's bounds (the schema's side; finiteness comes
        from the schema's ``allow_inf_nan=False``)."""
        from pydantic import Field

        options: dict[str, Any] = {**self.bounds, **kwargs}
        return Field(default, **options)


#: any finite number
FINITE = Real()
#: a finite number > 0
POSITIVE = Real(gt=0.0)
#: a finite number >= 0
NON_NEGATIVE = Real(ge=0.0)

#: a contact's friction coefficient (linearised cone): ``contacts[i].mu``, ``Contact(mu=)``
FRICTION = Real(gt=0.0)
#: [N] a contact's minimum normal force: ``contacts[i].f_min``, ``Contact(f_min=)``
CONTACT_F_MIN = Real(ge=0.0, unit="N")
#: [N] a contact's maximum normal force (also > f_min): ``contacts[i].f_max``
CONTACT_F_MAX = Real(gt=0.0, unit="N")
#: [s] command -> applied torque: ``simulator.plant.torque_delay``, ``Actuators(delay=)``
TORQUE_DELAY = Real(ge=0.0, le=1.0, unit="s")
#: [Hz] first-order lag of the applied torque: ``simulator.plant.actuator_bandwidth``
ACTUATOR_BANDWIDTH = Real(gt=0.0, unit="Hz")
#: [s] the shortest duration of a move (a minimum-jerk reference, a grab's pull):
#: shorter ones are numerically a jump
MIN_DURATION = 1e-9
#: [s] the duration of a move: a min_jerk reference's ``duration``, a grab's ``pull_time``
DURATION = Real(ge=MIN_DURATION, unit="s")
#: [s] a simulator's control period: ``simulator.dt``, ``PinocchioSimulator(dt=)``
TIME_STEP = Real(gt=0.0, unit="s")
#: [m] a length > 0 (a sole's length and width, a box's size)
LENGTH = Real(gt=0.0, unit="m")
#: [m] a geom's size entry (radius, half-length, half-size): obstacles, robot geoms
GEOM_SIZE = LENGTH
#: a standard deviation of sensor noise (``simulator.sensor_noise``)
SENSOR_NOISE = Real(ge=0.0)
#: a damping ratio (gains from ``damping_ratio``)
DAMPING_RATIO = Real(gt=0.0)


def force_range_problem(f_min: float, f_max: float) -> str | None:
    """What is wrong with a contact's normal force range (``f_min`` < ``f_max``), None when
    it is right; the values are each checked by :data:`CONTACT_F_MIN` / :data:`CONTACT_F_MAX`."""
    if not f_min < f_max:
        return f"need f_min < f_max [N], got f_min={f_min}, f_max={f_max}"
    return None


__all__ = [
    "ACTUATOR_BANDWIDTH",
    "CONTACT_F_MAX",
    "CONTACT_F_MIN",
    "DAMPING_RATIO",
    "DURATION",
    "FINITE",
    "FRICTION",
    "GEOM_SIZE",
    "LENGTH",
    "MIN_DURATION",
    "NON_NEGATIVE",
    "POSITIVE",
    "Real",
    "SENSOR_NOISE",
    "TIME_STEP",
    "TORQUE_DELAY",
    "force_range_problem",
]
