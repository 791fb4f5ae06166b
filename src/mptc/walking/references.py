"""Task references that follow a walking plan: feet (stance or swing) and torso heading."""

from __future__ import annotations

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

    def __call__(self, t: float) -> Triple:
        traj = self.plan.swing_at(t)
        if traj is not None:
            return traj.position(t)
        p, _ = self.plan.schedule.stance_foot_pose(self.plan.side, t)
        return p, self._zero, self._zero


class FootOrientationReference(OrientationReference):
    """Sole orientation: Rz(yaw) of the foothold in stance, the swing yaw profile in the air."""

    def __init__(self, schedule: WalkSchedule, side: str, apex_height: float = 0.05) -> None:
        super().__init__(np.eye(3))
        self.plan = _FootPlan(schedule, side, apex_height)
        self._zero = np.zeros(3)

    def yaw(self, t: float) -> tuple[float, float, float]:
        traj = self.plan.swing_at(t)
        if traj is not None:
            return traj.yaw(t)
        return self.plan.schedule.stance_foot_pose(self.plan.side, t)[1], 0.0, 0.0

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        psi, wd, wdd = self.yaw(t)
        return rot_z(psi), np.array([0.0, 0.0, wd]), np.array([0.0, 0.0, wdd])


class HeadingReference(OrientationReference):
    """R_ref = Rz(heading(t)) R0: a body (torso) turning with the mean yaw of the two feet."""

    def __init__(self, R0: np.ndarray, feet: list[FootOrientationReference]) -> None:
        super().__init__(R0)
        self.feet = feet
        self._yaw0 = np.mean([f.yaw(0.0)[0] for f in feet])
        self._R0 = pin.exp3(np.array([0.0, 0.0, -self._yaw0])) @ R0  # R0 without the start yaw

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        ys = np.array([f.yaw(t) for f in self.feet])
        # mean of angles near each other (feet never differ by more than pi/4)
        psi = ys[0, 0] + np.mean(np.angle(np.exp(1j * (ys[:, 0] - ys[0, 0]))))
        return (rot_z(psi) @ self._R0, np.array([0.0, 0.0, ys[:, 1].mean()]),
                np.array([0.0, 0.0, ys[:, 2].mean()]))
