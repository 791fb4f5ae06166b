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
from mptc.tasks.base import Task, TaskEval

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
        self.rows = np.array([AXES.index(a) for a in self.axes], dtype=int)
        self.dim = len(self.rows)
        self._needs_rotation = bool((self.rows >= 3).any())
        # fast-path layouts: "pose" (all six rows), "position" (x, y, z), "orientation"
        # (rx, ry, rz), or "rows" (any other subset)
        self._layout = {
            (0, 1, 2, 3, 4, 5): "pose",
            (0, 1, 2): "position",
            (3, 4, 5): "orientation",
        }.get(tuple(self.rows.tolist()), "rows")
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

    def evaluate(self, model: RobotModel, t: float) -> TaskEval:
        ft = model.frame(self.frame_id)
        p_ref, pd_ref, pdd_ref = self.position(t)
        err = np.empty(6)
        err[:3] = p_ref - ft.placement.translation
        if self._needs_rotation:
            R_ref, w_ref, wd_ref = self.orientation(t)
            err[3:] = pin.log3(R_ref @ ft.placement.rotation.T)
        else:
            w_ref = wd_ref = np.zeros(3)
            err[3:] = 0.0
        xd_ref = np.concatenate((pd_ref, w_ref))
        xdd_ref = np.concatenate((pdd_ref, wd_ref))
        r = self.rows
        J = ft.J[r]
        return TaskEval(
            x_err=err[r],
            xd_err=xd_ref[r] - J @ model.v,
            xd_ref=xd_ref[r],
            xdd_ref=xdd_ref[r],
            J=J,
            Jdot=ft.Jdot[r],
        )

    _fast_evaluate = evaluate

    def _append_rows(
        self,
        model: RobotModel,
        t: float,
        x_err: list,
        xd_ref: list,
        xdd_ref: list,
        J: list,
        Jdot: list,
    ) -> None:
        """Fast path of :meth:`evaluate` for :class:`mptc.stack.TaskStack` (see Task)."""
        layout = self._layout
        if layout == "rows":
            ev = self.evaluate(model, t)
            x_err.append(ev.x_err)
            xd_ref.append(ev.xd_ref)
            xdd_ref.append(ev.xdd_ref)
            J.append(ev.J)
            Jdot.append(ev.Jdot)
            return
        ft = model.frame(self.frame_id)
        pl = ft.placement
        if layout != "orientation":
            p_ref, pd_ref, pdd_ref = self.position(t)
            x_err.append(p_ref - pl.translation)
            xd_ref.append(pd_ref)
            xdd_ref.append(pdd_ref)
        if layout != "position":
            R_ref, w_ref, wd_ref = self.orientation(t)
            x_err.append(pin.log3(R_ref.dot(pl.rotation.T)))
            xd_ref.append(w_ref)
            xdd_ref.append(wd_ref)
        if layout == "pose":
            J.append(ft.J)
            Jdot.append(ft.Jdot)
        elif layout == "position":
            J.append(ft.J[:3])
            Jdot.append(ft.Jdot[:3])
        else:
            J.append(ft.J[3:])
            Jdot.append(ft.Jdot[3:])

    def row_labels(self) -> list[str]:
        return [f"{self.name}.{a}" for a in self.axes]


def _placement_at(model: RobotModel, frame_id: int, q: np.ndarray) -> pin.SE3:
    data = model.model.createData()
    pin.framesForwardKinematics(model.model, data, q)
    return data.oMf[frame_id].copy()
