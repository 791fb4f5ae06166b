"""Cartesian task on a frame: 6-D pose, 3-D position, 3-D orientation, or any axes of them.

Coordinates and Jacobian are ``LOCAL_WORLD_ALIGNED``: rows ``x, y, z`` are the frame
origin's position [m] in world axes, rows ``rx, ry, rz`` the orientation. The orientation
error is ``log3(R_ref R^T)`` [rad], a rotation vector in world axes, consistent with the
Jacobian's angular rows (world angular velocity). For an isotropic rotational stiffness
the potential energy 1/2 e^T K e then changes exactly at the rate e^T K (omega_ref - omega),
as eq. (13)-(19) assume.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from mptc.errors import TaskReferenceError
from mptc.model import RobotModel
from mptc.references import Constant, OrientationReference, VectorReference
from mptc.tasks.base import Task, TaskRows

AXES = ("x", "y", "z", "rx", "ry", "rz")


class CartesianTask(Task):
    """Track a frame's pose. ``axes`` selects rows of [x, y, z, rx, ry, rz] (default all six).

    ``position``: VectorReference of size 3 [m] (default: the frame's position at
    ``model.q_reference``); ``orientation``: OrientationReference (default: the frame's
    rotation there). Splitting one 6-D task into a position and an orientation task, or
    into single axes, decouples their error dynamics (paper Sec. IV-C).
    """

    def __init__(
        self,
        model: RobotModel,
        frame: str,
        axes: Sequence[str] = AXES,
        position: VectorReference | None = None,
        orientation: OrientationReference | None = None,
        name: str | None = None,
    ) -> None:
        self.frame = frame
        self.frame_id = model.frame_id(frame)
        self.name = name or frame
        bad = [a for a in axes if a not in AXES]
        if bad or not axes or len(set(axes)) != len(axes):
            raise TaskReferenceError(
                f"task {self.name!r}: axes must be distinct entries of {list(AXES)}, got {list(axes)}"
            )
        self.axes = [a for a in AXES if a in axes]
        self.row_index = np.array([AXES.index(a) for a in self.axes], dtype=int)
        self.dim = len(self.row_index)
        # row layouts that need no row selection: "pose" (all six rows), "position"
        # (x, y, z), "orientation" (rx, ry, rz); "rows" is any other subset
        self._layout = {
            (0, 1, 2, 3, 4, 5): "pose",
            (0, 1, 2): "position",
            (3, 4, 5): "orientation",
        }.get(tuple(self.row_index.tolist()), "rows")
        placement = _placement_at(model, self.frame_id, model.q_reference)
        self.position = position if position is not None else Constant(placement.translation.copy())
        if self.position.size != 3:
            raise TaskReferenceError(f"task {self.name!r}: position reference must have size 3")
        self.orientation = (
            orientation
            if orientation is not None
            else OrientationReference(placement.rotation.copy())
        )

    def set_reference(self, reference: object) -> None:
        """Replace the position (VectorReference) or orientation (OrientationReference) reference."""
        if isinstance(reference, OrientationReference):
            self.orientation = reference
        elif isinstance(reference, VectorReference) and reference.size == 3:
            self.position = reference
        else:
            raise TaskReferenceError(
                f"task {self.name!r}: reference must be a size-3 VectorReference or an OrientationReference"
            )

    def rows(self, model: RobotModel, t: float) -> TaskRows:
        ft = model.frame(self.frame_id)
        pl = ft.placement
        layout = self._layout
        if layout == "position":
            p_ref, pd_ref, pdd_ref = self.position(t)
            return TaskRows(p_ref - pl.translation, pd_ref, pdd_ref, ft.J[:3], ft.Jdot[:3])
        R_ref, w_ref, wd_ref = self.orientation(t)
        e_rot = pin.log3(R_ref.dot(pl.rotation.T))
        if layout == "orientation":
            return TaskRows(e_rot, w_ref, wd_ref, ft.J[3:], ft.Jdot[3:])
        p_ref, pd_ref, pdd_ref = self.position(t)
        x_err = np.concatenate((p_ref - pl.translation, e_rot))
        xd_ref = np.concatenate((pd_ref, w_ref))
        xdd_ref = np.concatenate((pdd_ref, wd_ref))
        if layout == "pose":
            return TaskRows(x_err, xd_ref, xdd_ref, ft.J, ft.Jdot)
        r = self.row_index  # any other subset of the six rows
        return TaskRows(x_err[r], xd_ref[r], xdd_ref[r], ft.J[r], ft.Jdot[r])

    def row_labels(self) -> list[str]:
        return [f"{self.name}.{a}" for a in self.axes]


def _placement_at(model: RobotModel, frame_id: int, q: np.ndarray) -> pin.SE3:
    data = model.model.createData()
    pin.framesForwardKinematics(model.model, data, q)
    return data.oMf[frame_id].copy()
