"""Task references that follow a walking plan: feet (stance or swing) and torso heading."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from mptc.references import OrientationReference, Triple, VectorReference
from mptc.walking.footsteps import rot_z
from mptc.walking.schedule import WalkSchedule
from mptc.walking.swing import SwingTrajectory


class _FootPlan:
    """Where foot ``side`` should be at time t: its foothold, or its swing trajectory."""

    def __init__(self, schedule: WalkSchedule, side: str, apex_height: float) -> None:
        self.schedule, self.side, self.apex = schedule, side, apex_height
        self._swings: dict[int, SwingTrajectory] = {}

    def swing_at(self, t: float) -> SwingTrajectory | None:
        ph = self.schedule.phase(t)
        if ph.kind != "single" or self.schedule.swing_side(ph.k) != self.side:
            return None
        traj = self._swings.get(ph.k)
        if traj is None:
            traj = self._swings[ph.k] = self.schedule.swing_trajectory(ph.k, self.apex)
        return traj


class FootPositionReference(VectorReference):
    """Sole position [m]: the foothold in stance, the swing trajectory in the air."""

    size = 3

    def __init__(self, schedule: WalkSchedule, side: str, apex_height: float = 0.05) -> None:
        self.plan = _FootPlan(schedule, side, apex_height)
        self._zero = np.zeros(3)
        self._zero.setflags(write=False)
        self._last: tuple[float, Triple] | None = None  # one evaluation per tick

    def __call__(self, t: float) -> Triple:
        if self._last is not None and self._last[0] == t:
            return self._last[1]
        traj = self.plan.swing_at(t)
        if traj is not None:
            out = traj.position(t)
        else:
            # in stance: the foothold's own (read-only) position, no copy per tick
            out = (self.plan.schedule.foothold(self.plan.side, t).position, self._zero, self._zero)
        self._last = (t, out)
        return out


class FootOrientationReference(OrientationReference):
    """Sole orientation: Rz(yaw) of the foothold in stance, the swing yaw profile in the air."""

    def __init__(self, schedule: WalkSchedule, side: str, apex_height: float = 0.05) -> None:
        super().__init__(np.eye(3))
        self.plan = _FootPlan(schedule, side, apex_height)
        self._zero = np.zeros(3)
        self._zero.setflags(write=False)
        self._last: tuple[float, tuple[float, float, float]] | None = None
        self._stance: tuple[object, tuple[np.ndarray, np.ndarray, np.ndarray]] | None = None

    def yaw(self, t: float) -> tuple[float, float, float]:
        """(yaw [rad], rate [rad/s], acceleration [rad/s^2]) of the sole at t."""
        if self._last is not None and self._last[0] == t:
            return self._last[1]
        traj = self.plan.swing_at(t)
        out = (
            traj.yaw(t)
            if traj is not None
            else (self.plan.schedule.foothold(self.plan.side, t).yaw, 0.0, 0.0)
        )
        self._last = (t, out)
        return out

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self.plan.swing_at(t) is None:
            # in stance: one read-only (R, 0, 0) per foothold instead of new arrays per tick
            foothold = self.plan.schedule.foothold(self.plan.side, t)
            cached = self._stance
            if cached is None or cached[0] is not foothold:
                R = rot_z(foothold.yaw)
                R.setflags(write=False)
                cached = self._stance = (foothold, (R, self._zero, self._zero))
            return cached[1]
        psi, wd, wdd = self.yaw(t)
        return rot_z(psi), np.array([0.0, 0.0, wd]), np.array([0.0, 0.0, wdd])


class HeadingReference(OrientationReference):
    """R_ref = Rz(heading(t)) R0: a body (torso) turning with the mean yaw of the two feet."""

    def __init__(self, R0: np.ndarray, feet: list[FootOrientationReference]) -> None:
        super().__init__(R0)
        if len(feet) != 2:
            raise ValueError("HeadingReference follows exactly two feet")
        self.feet = feet
        self._yaw0 = np.mean([f.yaw(0.0)[0] for f in feet])
        self._R0 = pin.exp3(np.array([0.0, 0.0, -self._yaw0])) @ R0  # R0 without the start yaw

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        (a, da, dda), (b, db, ddb) = (f.yaw(t) for f in self.feet)
        # mean of two angles near each other (the feet never differ by more than pi/4)
        psi = a + 0.5 * math.remainder(b - a, math.tau)
        return (
            rot_z(psi).dot(self._R0),
            np.array([0.0, 0.0, 0.5 * (da + db)]),
            np.array([0.0, 0.0, 0.5 * (dda + ddb)]),
        )
