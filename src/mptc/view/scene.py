"""What a view of a run draws besides the robot, at one tick: the Cartesian tasks' targets,
the centre of mass, the divergent component of motion (DCM) and the contact forces.

Shared by the 3-D recording (:mod:`mptc.view.recording`) and the video overlay
(:mod:`mptc.view.overlay`). Targets are read from the tasks while the run goes
(:class:`TargetTrace`): references changed by events or set live are what the controller
tracked at that tick, not what the scenario file says.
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
    """The Cartesian tasks of a task stack (those inside merged FC-PTC tasks too)."""
    from mptc.run.recorders import task_leaves

    leaves = [leaf for e in stack.entries for leaf in task_leaves(e.task)]
    return [t for t in leaves if isinstance(t, CartesianTask)]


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


class TargetTrace:
    """A frame callback (:data:`mptc.run.loop.FrameCallback`) that keeps the targets of every
    logged tick: row i of :meth:`arrays` belongs to row i of the run's log."""

    def __init__(self, stack: Any) -> None:
        self.tasks = cartesian_tasks(stack)
        self.rows: list[list[tuple[np.ndarray, np.ndarray]]] = []

    def tick(self, t: float, q: np.ndarray, v: np.ndarray, info: dict) -> None:
        # in the loop: the references' values only (copies: a live target may change)
        self.rows.append(
            [(k.position(t)[0].copy(), k.orientation(t)[0].copy()) for k in self.tasks]
        )

    def arrays(self, n_rows: int) -> list[tuple[Target, np.ndarray, np.ndarray]]:
        """Per task: (its target at the first row, positions (n, 3), rotations (n, 3, 3))
        over the first ``n_rows`` rows."""
        rows = self.rows[:n_rows]
        if not rows:
            return []
        out = []
        for k, task in enumerate(self.tasks):
            pos = np.array([r[k][0] for r in rows], dtype=float)
            rot = np.array([r[k][1] for r in rows], dtype=float)
            out.append((_target(task, pos[0], rot[0]), pos, rot))
        return out


def cartesian_errors(
    model: RobotModel, q: np.ndarray, targets: list[tuple[Target, np.ndarray, np.ndarray]]
) -> dict[str, tuple[np.ndarray, np.ndarray, list[str]]]:
    """Per Cartesian task (``targets``: :meth:`TargetTrace.arrays`), the errors the controller
    tracks at each logged q (:mod:`mptc.tasks.cartesian`): position p_ref - p [m] and
    orientation log3(R_ref R^T) [rad], both (N, 3) in world axes, and the task's axes."""
    data = model.model.createData()
    out = {}
    for first, pos, rot in targets:
        fid = model.frame_id(first.frame)
        dp, dr = np.empty((len(q), 3)), np.empty((len(q), 3))
        for i, qi in enumerate(q):
            pin.framesForwardKinematics(model.model, data, qi)
            pl = data.oMf[fid]
            dp[i] = pos[i] - pl.translation
            dr[i] = pin.log3(rot[i] @ pl.rotation.T)
        out[first.task] = (dp, dr, list(first.axes))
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
    "TargetTrace",
    "LiveScene",
    "cartesian_tasks",
    "targets_at",
    "cartesian_errors",
    "dcm",
    "FORCE_SCALE",
]
