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

import numpy as np

from mptc.errors import ConfigurationError, MptcError


@dataclass(frozen=True)
class Real:
    """A finite real number within optional bounds; ``unit`` is named in messages."""

    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    unit: str = ""
    #: 0 is accepted too, outside the bounds (a ramp of 0 s: none)
    or_zero: bool = False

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
        text = f"0 or {text}" if self.or_zero else text
        return f"{text} [{self.unit}]" if self.unit else text

    def contains(self, value: float) -> bool:
        """Whether the real number ``value`` is finite and within the bounds."""
        x = float(value)
        if self.or_zero and x == 0.0:
            return True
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

    def check_all(
        self, values: object, what: str, error: type[MptcError] = ConfigurationError
    ) -> np.ndarray:
        """``values`` (a number or an array of them) as a float array with every entry in
        the range, else ``error`` naming the first entry that is not."""
        arr = np.asarray(values, dtype=float) if _all_real(values) else None
        if arr is None:
            raise error(f"{what} must be {self.describe()} (or an array of them), got {values!r}")
        for x in arr.reshape(-1):
            if not self.contains(x):
                raise error(f"{what} must be {self.describe()} (each entry), got {values!r}")
        return arr

    def field(self, default: Any = ..., **kwargs: Any) -> Any:
        """A pydantic ``Field`` with this range's bounds (the schema's side; finiteness comes
        from the schema's ``allow_inf_nan=False``). A range that also takes 0 (``or_zero``)
        gets ``ge=0`` only: its model checks the rest with :meth:`valid` in a validator."""
        from pydantic import Field

        bounds = {"ge": 0.0} if self.or_zero else self.bounds
        options: dict[str, Any] = {**bounds, **kwargs}
        return Field(default, **options)

    def valid(self, value: float) -> float:
        """``value`` when it is in the range, else a ValueError saying the range (a pydantic
        validator's way to refuse it)."""
        problem = self.problem(value)
        if problem is not None:
            raise ValueError(f"{problem}, got {value!r}")
        return float(value)


def _all_real(values: object) -> bool:
    """Whether ``values`` is a real number or a (nested) sequence or array of them."""
    if isinstance(values, np.ndarray):
        return values.dtype.kind in "iuf"
    if isinstance(values, (list, tuple)):
        return all(_all_real(v) for v in values)
    return isinstance(values, _RealNumber) and not isinstance(values, bool)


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
#: [s] a time: a min_jerk reference's start
TIME = Real(unit="s")
#: [s] a sine reference's fade-in, 0 for none: ``reference.ramp``, ``Sinusoid(ramp=)``
RAMP = Real(ge=MIN_DURATION, unit="s", or_zero=True)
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
#: a plant's scale of the link masses and of their rotational inertias:
#: ``simulator.plant.mass_scale`` / ``inertia_scale``, ``RobotModel.scaled``
MASS_SCALE = Real(gt=0.0)
#: [1/s] the DCM error gain: a dcm task's ``k_xi``, ``DCMTask(k_xi=)``
DCM_GAIN = Real(gt=0.0, unit="1/s")
#: [rad or m] how far inside its position limits the QP keeps a joint: ``JointLimits(margin=)``
LIMIT_MARGIN = Real(ge=0.0, unit="rad or m")
#: [rad/s^2] a joint's largest acceleration in the limit rows: ``JointLimits(max_acceleration=)``
MAX_ACCELERATION = Real(gt=0.0, unit="rad/s^2")
#: [m] the largest |step_length| and step_width, and the largest |lateral|, of a footstep plan
MAX_STEP_LENGTH = 1.0
MAX_LATERAL = 0.5
#: [m] a walk's forward advance per step: ``walking.step_length``, ``plan_footsteps``
STEP_LENGTH = Real(gt=-MAX_STEP_LENGTH, lt=MAX_STEP_LENGTH, unit="m")
#: [m] the distance between the feet: ``walking.step_width``, ``plan_footsteps``
STEP_WIDTH = Real(gt=0.0, lt=MAX_STEP_LENGTH, unit="m")
#: [m] a walk's sideways advance per step: ``walking.lateral``, ``plan_footsteps``
LATERAL_STEP = Real(gt=-MAX_LATERAL, lt=MAX_LATERAL, unit="m")


@dataclass(frozen=True)
class GainRange:
    """What a gain matrix must be (``kind``, in messages) and the range of each entry of a
    scalar or diagonal one (:func:`gain_entries_problem`)."""

    entries: Real
    kind: str


#: a task's stiffness K (``tasks[i].K``, :func:`mptc.laws.gain_matrix`)
STIFFNESS = GainRange(Real(gt=0.0), "positive definite")
#: a task's damping D (``tasks[i].D``)
DAMPING = GainRange(Real(ge=0.0), "positive semi-definite")
#: an ID law's kp, kd (``tasks[i].id_gains``, ``IDLaw``)
ID_GAIN = GainRange(Real(gt=0.0), "a matrix whose eigenvalues have a positive real part")


def gain_entries_problem(value: object, gain: GainRange) -> str | None:
    """What is wrong with a scalar or diagonal gain (a number or a flat list of numbers; a
    full matrix is checked by its eigenvalues where the law is built), None when each entry
    is within ``gain.entries``."""
    if isinstance(value, np.ndarray):
        if value.ndim > 1:
            return None
        entries = value.reshape(-1).tolist()
    elif isinstance(value, (list, tuple)):
        if any(isinstance(x, (list, tuple, np.ndarray)) for x in value):
            return None
        entries = list(value)
    else:
        entries = [value]
    for x in entries:
        problem = gain.entries.problem(x)
        if problem is not None:
            return (
                f"must be {gain.kind}: each entry of a scalar or diagonal gain {problem}, got {x!r}"
            )
    return None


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
    "DAMPING",
    "DAMPING_RATIO",
    "DCM_GAIN",
    "ID_GAIN",
    "LATERAL_STEP",
    "LIMIT_MARGIN",
    "MASS_SCALE",
    "MAX_ACCELERATION",
    "MAX_LATERAL",
    "MAX_STEP_LENGTH",
    "STEP_LENGTH",
    "STEP_WIDTH",
    "STIFFNESS",
    "DURATION",
    "FINITE",
    "FRICTION",
    "GainRange",
    "GEOM_SIZE",
    "LENGTH",
    "MIN_DURATION",
    "NON_NEGATIVE",
    "POSITIVE",
    "Real",
    "SENSOR_NOISE",
    "RAMP",
    "TIME",
    "TIME_STEP",
    "TORQUE_DELAY",
    "force_range_problem",
    "gain_entries_problem",
]
