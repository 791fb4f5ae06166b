"""What a view of a run draws besides the robot, at one tick: the Cartesian tasks' targets,
the centre of mass, the divergent component of motion (DCM) and the contact forces.

Shared by the 3-D recording (:mod:`mptc.view.recording`) and the video overlay
(:mod:`mptc.view.overlay`). Targets come from the log's ``cartesian_target`` (what the
controller tracked at that tick: references changed by events or set live included) or,
live in a video, from the tasks themselves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from mptc.model import RobotModel
from mptc.tasks import CartesianTask

#: length of a contact force arrow per newton [m/N] (a 450 N sole force: a 0.45 m arrow)
FORCE_SCALE = 1e-3
#: standard gravity [m/s^2] of the DCM's time constant sqrt(z / g)
GRAVITY = 9.81


@dataclass
class Target:
    """One Cartesian task's target at a tick: ``position`` [m] and ``rotation`` (3x3) in the
    world; ``has_position`` / ``has_orientation``: the task tracks (some of) those rows."""

    task: str
    frame: str
    position: np.ndarray
    rotation: np.ndarray
    has_position: bool
    has_orientation: bool
    axes: tuple[str, ...] = ()


def cartesian_tasks(stack: Any) -> list[CartesianTask]:
    """The Cartesian tasks of a task stack (those inside merged FC-PTC tasks too), in the
    order of the log's ``cartesian_*`` columns (:class:`mptc.run.recorders.CartesianRecorder`)."""
    from mptc.run.recorders import stack_leaves

    return [t for t in stack_leaves(stack) if isinstance(t, CartesianTask)]


def _target(task: CartesianTask, position: np.ndarray, rotation: np.ndarray) -> Target:
    rows = set(task.axes)
    return Target(
        task.name,
        task.frame,
        position,
        rotation,
        bool(rows & {"x", "y", "z"}),
        bool(rows & {"rx", "ry", "rz"}),
        tuple(task.axes),
    )


def targets_at(tasks: list[CartesianTask], t: float) -> list[Target]:
    """The targets of ``tasks`` at time t [s] (their references' values)."""
    return [
        _target(
            task,
            np.array(task.position(t)[0], dtype=float),
            np.array(task.orientation(t)[0], dtype=float),
        )
        for task in tasks
    ]


def pose_rotations(poses: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotation matrices of (N, 7) logged poses [x, y, z, qx, qy, qz, qw]."""
    return np.array([pin.Quaternion(p[6], p[3], p[4], p[5]).toRotationMatrix() for p in poses])


def cartesian_errors(
    log: dict[str, np.ndarray], names: list[str], axes: list[list[str]] | None = None
) -> dict[str, tuple[np.ndarray, np.ndarray, list[str]]]:
    """Per Cartesian task (``names``: the order of the log's ``cartesian_target`` /
    ``cartesian_pose`` columns), the errors the controller tracks (:mod:`mptc.tasks.cartesian`):
    position p_ref - p [m] and orientation log3(R_ref R^T) [rad], both (N, 3) in world axes,
    and the task's axes (``axes``; all six when not given)."""
    target, pose = np.asarray(log["cartesian_target"]), np.asarray(log["cartesian_pose"])
    out = {}
    for k, name in enumerate(names):
        R_ref, R = pose_rotations(target[:, k]), pose_rotations(pose[:, k])
        dr = np.array([pin.log3(a @ b.T) for a, b in zip(R_ref, R, strict=True)]).reshape(-1, 3)
        tracked = list(axes[k]) if axes is not None else ["x", "y", "z", "rx", "ry", "rz"]
        out[name] = (target[:, k, :3] - pose[:, k, :3], dr, tracked)
    return out


def dcm(com: np.ndarray, com_velocity: np.ndarray, b: float | None = None) -> np.ndarray:
    """DCM xi = c + b cdot [m] with time constant b [s] (the walking plan's); without one, the
    linear-inverted-pendulum constant sqrt(c_z / g) of the CoM's height over the floor z = 0."""
    if b is None:
        b = math.sqrt(max(float(com[2]), 1e-6) / GRAVITY)
    return com + b * com_velocity


class LiveScene:
    """The CoM, DCM and frame placements at a state, on a Pinocchio Data of its own (the
    controller's is untouched)."""

    def __init__(self, model: RobotModel, dcm_b: float | None = None) -> None:
        self.model, self.dcm_b = model, dcm_b
        self.data = model.model.createData()

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        m = self.model.model
        pin.centerOfMass(m, self.data, q, v)  # forward kinematics of (q, v) too
        pin.updateFramePlacements(m, self.data)

    @property
    def com(self) -> np.ndarray:
        return self.data.com[0].copy()

    @property
    def dcm(self) -> np.ndarray:
        return dcm(self.data.com[0], self.data.vcom[0], self.dcm_b)

    def placement(self, frame: str) -> pin.SE3:
        return self.data.oMf[self.model.frame_id(frame)]


__all__ = [
    "Target",
    "pose_rotations",
    "LiveScene",
    "cartesian_tasks",
    "targets_at",
    "cartesian_errors",
    "dcm",
    "FORCE_SCALE",
]
