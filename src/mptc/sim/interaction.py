"""Interaction with the environment, without MuJoCo: the sizes of obstacle and robot geoms,
and the spring-damper law of a simulated person holding a robot frame (:class:`Grab`).

Kept free of simulator imports so that the scenario schema can validate sizes with the same
rule the MuJoCo builder applies (:func:`geom_size_problem`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mptc.errors import ConfigurationError
from mptc.reals import DURATION, GEOM_SIZE
from mptc.references import MinimumJerk

#: a total normal force above this [N] counts as "in contact" (transitions, stability)
CONTACT_FORCE_N = 1.0

#: entries of ``size`` per geom type: box half-sizes (x, y, z) [m]; sphere radius [m];
#: capsule / cylinder (radius, half-length) [m] (MuJoCo's convention)
GEOM_SIZES = {"box": 3, "sphere": 1, "capsule": 2, "cylinder": 2}


def geom_size_problem(kind: str, size: object) -> str | None:
    """What is wrong with ``size`` for a geom of type ``kind`` (None: nothing): the number
    of entries of :data:`GEOM_SIZES`, each finite and > 0 [m]."""
    if kind not in GEOM_SIZES:
        return f"unknown geom type {kind!r}; use one of {sorted(GEOM_SIZES)}"
    try:
        vals = [float(x) for x in size]  # type: ignore[attr-defined]
    except (TypeError, ValueError):
        return f"size must be a list of numbers [m], got {size!r}"
    n = GEOM_SIZES[kind]
    what = {"box": "half-sizes (x, y, z)", "sphere": "radius", "capsule": "(radius, half-length)"}
    if len(vals) != n:
        label = what.get(kind, "(radius, half-length)")
        return f"a {kind} has {n} size entries {label} [m], got {len(vals)}"
    if any(GEOM_SIZE.problem(x) for x in vals):
        return f"every size entry of a {kind} must be > 0 m, got {vals}"
    return None


def check_geom_size(kind: str, size: object, context: str) -> tuple[float, ...]:
    """``size`` as floats, else ConfigurationError naming ``context``."""
    problem = geom_size_problem(kind, size)
    if problem is not None:
        raise ConfigurationError(f"{context}: {problem}")
    return tuple(float(x) for x in size)  # type: ignore[attr-defined]


@dataclass
class Grab:
    """A simulated person holding ``frame`` over [start, end) [s]: their hand starts where the
    frame is when they grab it (``anchor``, world [m]) and moves by ``pull`` [m] (world axes)
    along a minimum-jerk path of ``pull_time`` [s], then holds until they let go at ``end``.
    The force on the robot (world axes, at the frame origin, no torque) is the spring-damper
    law of :meth:`force`; ``stiffness`` K_h [N/m] and ``damping`` D_h [N s/m] per world axis.
    """

    name: str
    start: float
    end: float
    frame: str
    stiffness: np.ndarray  # (3,) [N/m]
    damping: np.ndarray  # (3,) [N s/m]
    pull: np.ndarray  # (3,) [m]
    pull_time: float  # [s]

    def __post_init__(self) -> None:
        self.stiffness = _axes("stiffness", self.stiffness, self.name, positive=True)
        self.damping = _axes("damping", self.damping, self.name, positive=False)
        self.pull = _axes("pull", self.pull, self.name, positive=None)
        self.pull_time = DURATION.check(self.pull_time, f"Grab {self.name!r}: pull_time")
        if not self.end > self.start:
            raise ConfigurationError(f"Grab {self.name!r}: end must be after start")
        self._path = MinimumJerk(np.zeros(3), self.pull, self.start, self.pull_time)

    def hand(self, t: float, anchor: np.ndarray) -> np.ndarray:
        """p_h(t) [m]: the person's hand, ``anchor`` + s((t - start) / pull_time) pull, s the
        minimum-jerk profile (:class:`~mptc.references.MinimumJerk`)."""
        return anchor + self._path(t)[0]

    def force(self, t: float, anchor: np.ndarray, p: np.ndarray, v: np.ndarray) -> np.ndarray:
        """F = K_h (p_h(t) - p) - D_h v [N] on the robot at the frame (world axes); ``p``,
        ``v``: the frame origin's position [m] and velocity [m/s] in the world."""
        return self.stiffness * (self.hand(t, anchor) - p) - self.damping * v


@dataclass
class GrabSample:
    """One grab at time ``t`` [s]: the person's ``force`` on the robot [N], their ``hand``
    p_h [m], the frame's position ``pos`` [m] and velocity ``vel`` [m/s] (world axes)."""

    t: float
    force: np.ndarray
    hand: np.ndarray
    pos: np.ndarray
    vel: np.ndarray


def _axes(what: str, value: object, name: str, positive: bool | None) -> np.ndarray:
    """A scalar or 3-vector as 3 finite floats (> 0 if ``positive``, >= 0 if False)."""
    try:
        arr = np.broadcast_to(np.asarray(value, dtype=float), (3,)).copy()
    except (TypeError, ValueError):
        raise ConfigurationError(
            f"Grab {name!r}: {what} must be a number or 3 numbers (x, y, z), got {value!r}"
        ) from None
    if not np.isfinite(arr).all():
        raise ConfigurationError(f"Grab {name!r}: {what} has NaN/inf entries")
    if positive is True and not (arr > 0).all():
        raise ConfigurationError(f"Grab {name!r}: {what} must be > 0, got {arr}")
    if positive is False and not (arr >= 0).all():
        raise ConfigurationError(f"Grab {name!r}: {what} must be >= 0, got {arr}")
    return arr


__all__ = [
    "CONTACT_FORCE_N",
    "GEOM_SIZES",
    "Grab",
    "GrabSample",
    "check_geom_size",
    "geom_size_problem",
]
