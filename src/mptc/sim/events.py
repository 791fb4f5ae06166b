"""Simulation events: instantaneous (velocity jump, reference change) and windowed
(joint torque offset tau_int, external wrench on a link)."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import numpy as np

from mptc.errors import ConfigurationError
from mptc.references import VectorReference
from mptc.sim.interaction import Grab


@dataclass
class VelocityJump:
    """At time ``at`` [s] add ``delta`` [rad/s] to the velocities of ``v_idx``."""

    name: str
    at: float
    v_idx: np.ndarray
    delta: np.ndarray


@dataclass
class ReferenceChange:
    """At time ``at`` [s] give task ``task`` a new reference: ``reference``, or, when
    ``at_state`` is given, the one it builds from the robot's configuration q at that time
    (a target the file leaves unset holds where the task is then, :meth:`reference_at`)."""

    name: str
    at: float
    task: str
    reference: object
    at_state: Callable[[np.ndarray], object] | None = None

    def reference_at(self, q: np.ndarray) -> object:
        """The reference the task gets when the event fires at configuration ``q``."""
        return self.reference if self.at_state is None else self.at_state(q)


@dataclass
class TorqueOffset:
    """Joint torque offset tau_int [Nm] on the actuated joints over [start, end) (eq. 2).

    ``tau`` has n_act entries, one per actuated joint in ``robot.joint_names`` order (no
    floating-base rows), in every simulator; :func:`check_perturbations` refuses other sizes.
    """

    name: str
    start: float
    end: float
    tau: np.ndarray  # (n_act,)


@dataclass
class ExternalWrench:
    """Wrench [N, Nm] in world axes at the origin of ``frame`` over [start, end)."""

    name: str
    start: float
    end: float
    frame: str
    wrench: np.ndarray


Event = VelocityJump | ReferenceChange | TorqueOffset | ExternalWrench | Grab
#: the events a simulator applies by itself over a window (``Simulator.perturb``)
Windowed = TorqueOffset | ExternalWrench | Grab


@dataclass
class EventSchedule:
    """The events of one run, with bookkeeping of which instantaneous ones have fired."""

    events: list[Event] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._fired: set[str] = set()

    def due(self, t: float, dt: float) -> list[VelocityJump | ReferenceChange]:
        """Instantaneous events with at <= t + dt/2 that have not fired yet (fires them)."""
        out: list[VelocityJump | ReferenceChange] = []
        for e in self.events:
            if (
                isinstance(e, (VelocityJump, ReferenceChange))
                and e.name not in self._fired
                and e.at <= t + 0.5 * dt
            ):
                self._fired.add(e.name)
                out.append(e)
        return out

    def perturbations(self) -> list[Windowed]:
        """The windowed events, which a simulator applies by itself (``Simulator.perturb``)."""
        return [e for e in self.events if isinstance(e, (TorqueOffset, ExternalWrench, Grab))]

    def windows(self) -> list[tuple[float, float]]:
        """[start, end) windows of the persistent perturbations."""
        return [(e.start, e.end) for e in self.perturbations()]

    def instants(self) -> list[float]:
        return [e.at for e in self.events if isinstance(e, (VelocityJump, ReferenceChange))]

    def without(self, name: str) -> EventSchedule:
        """The same schedule without event ``name`` (for twin runs)."""
        return EventSchedule([e for e in self.events if e.name != name])


def active(e: Windowed, t: float) -> bool:
    """Whether a windowed event acts at time ``t`` [s]: start <= t < end."""
    return e.start <= t < e.end


def check_perturbations(events: Iterable[object], n_act: int, context: str) -> list[Windowed]:
    """The events as a list, each checked: a TorqueOffset with a finite ``tau`` of n_act
    entries, an ExternalWrench with a finite 6-vector ``wrench``, a Grab (checked when made;
    frames are the simulator's to check). Raises ConfigurationError naming the event, the
    expected and the given size."""
    out: list[Windowed] = []
    for e in events:
        if isinstance(e, Grab):
            out.append(e)
            continue
        if isinstance(e, TorqueOffset):
            what, value, size = "tau", e.tau, n_act
            hint = f" (one per actuated joint, robot.joint_names order), got {np.shape(value)}"
        elif isinstance(e, ExternalWrench):
            what, value, size = "wrench", e.wrench, 6
            hint = f" [f (N); torque (Nm)], got {np.shape(value)}"
        else:
            raise ConfigurationError(
                f"{context}: {e!r} is not a TorqueOffset, an ExternalWrench or a Grab"
            )
        arr = np.asarray(value, dtype=float)
        if arr.shape != (size,):
            raise ConfigurationError(
                f"{context}: {type(e).__name__} {e.name!r}: {what} must have {size} entries{hint}"
            )
        if not np.isfinite(arr).all():
            raise ConfigurationError(
                f"{context}: {type(e).__name__} {e.name!r}: {what} has NaN/inf entries"
            )
        out.append(e)
    return out


__all__ = [
    "VelocityJump",
    "ReferenceChange",
    "TorqueOffset",
    "ExternalWrench",
    "Grab",
    "Windowed",
    "Event",
    "EventSchedule",
    "active",
    "check_perturbations",
    "VectorReference",
]
