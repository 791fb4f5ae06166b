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
from mptc.model import FrameTerms, RobotModel
from mptc.references import (
    Constant,
    LiveOrientation,
    LiveTarget,
    OrientationReference,
    VectorReference,
)
from mptc.tasks.base import ROWS_FRAME, RowBuffers, RowProgram, Task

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
        if not isinstance(frame, str):
            raise TaskReferenceError(
                f"CartesianTask: frame must be a frame name (str), e.g. one of "
                f"model.frame_names, got {frame!r} ({type(frame).__name__})"
            )
        if name is not None and not isinstance(name, str):
            raise TaskReferenceError(f"CartesianTask: name must be a str, got {name!r}")
        if isinstance(axes, np.ndarray):  # np.array(["x", "y"]): a list of names too
            axes = axes.tolist()
        if isinstance(axes, str) and axes not in AXES:
            raise TaskReferenceError(
                f"task {name or frame!r}: axes must be a list of entries of {list(AXES)}, "
                f"got the string {axes!r}"
            )
        if isinstance(axes, str):
            axes = [axes]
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
        #: the frame Jacobian's rows of the three whole-block layouts (basic slices: views)
        self._frame_rows = {
            "pose": slice(None),
            "position": slice(0, 3),
            "orientation": slice(3, 6),
        }.get(self._layout, slice(None))
        placement = _placement_at(model, self.frame_id, model.q_reference)
        self.position = position if position is not None else Constant(placement.translation.copy())
        if not isinstance(self.position, VectorReference) or self.position.size != 3:
            raise TaskReferenceError(
                f"task {self.name!r}: position must be a VectorReference of size 3 (e.g. "
                f"mptc.references.Constant([x, y, z])), got {position!r}"
            )
        if orientation is not None and not isinstance(orientation, OrientationReference):
            raise TaskReferenceError(
                f"task {self.name!r}: orientation must be an OrientationReference (e.g. "
                f"OrientationReference(R)), got {type(orientation).__name__}"
            )
        self.orientation = (
            orientation
            if orientation is not None
            else OrientationReference(placement.rotation.copy())
        )

    def set_target(  # type: ignore[override]
        self,
        pose: pin.SE3 | None = None,
        twist: object = None,
        acceleration: object = None,
        *,
        position: object = None,
        rotation: np.ndarray | None = None,
    ) -> None:
        """Track a target set from the user's own loop between ticks: ``pose`` (a ``pin.SE3``,
        world) or ``position`` [m] and/or ``rotation`` (3x3); ``twist`` [v; w] [m/s, rad/s]
        and ``acceleration`` [m/s^2, rad/s^2] (6 entries each, world axes, default 0). What
        is not given keeps its current reference."""
        if pose is not None:
            if not isinstance(pose, pin.SE3):
                raise TaskReferenceError(f"task {self.name!r}: pose must be a pinocchio.SE3")
            position, rotation = pose.translation, pose.rotation
        tw = np.zeros(6) if twist is None else _six(self.name, "twist", twist)
        acc = np.zeros(6) if acceleration is None else _six(self.name, "acceleration", acceleration)
        if position is not None:
            if isinstance(self.position, LiveTarget):
                self.position.set(position, tw[:3], acc[:3])
            else:
                live = LiveTarget(position, tw[:3], acc[:3])
                if live.size != 3:
                    raise TaskReferenceError(f"task {self.name!r}: position needs 3 entries")
                self.position = live
        if rotation is not None:
            if isinstance(self.orientation, LiveOrientation):
                self.orientation.set(rotation, tw[3:], acc[3:])
            else:
                self.orientation = LiveOrientation(rotation, tw[3:], acc[3:])
        if position is None and rotation is None:
            raise TaskReferenceError(f"task {self.name!r}: give a pose, a position or a rotation")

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

    def compiled_rows(self) -> RowProgram:
        layout = self._layout
        return RowProgram(
            ROWS_FRAME, tuple(self.row_index.tolist()), frame=int(self.frame_id),
            position=layout != "orientation", orientation=layout != "position",
        )  # fmt: skip

    def reference_pieces(self, t: float) -> Sequence[np.ndarray]:
        layout = self._layout
        pieces: list[np.ndarray] = []
        if layout != "orientation":
            pieces.extend(self.position(t))
        if layout != "position":
            R_ref, w_ref, wd_ref = self.orientation(t)
            pieces += (R_ref.ravel(), w_ref, wd_ref)
        return pieces

    def write_rows(self, model: RobotModel, t: float, out: RowBuffers) -> None:
        ft = model.frame(self.frame_id)
        pl = ft.placement
        layout = self._layout
        if layout == "rows":  # any other subset of the six rows: select from all six
            full = RowBuffers()
            self._write_pose(ft, t, full)
            x, xd_ref, xdd_ref, J, Jdot = full.concatenated()
            r = self.row_index
            out.add(x[r], xd_ref[r], xdd_ref[r], J[r], Jdot[r])
            return
        if layout != "orientation":
            p_ref, pd_ref, pdd_ref = self.position(t)
            out.x_err.append(p_ref - pl.translation)
            out.xd_ref.append(pd_ref)
            out.xdd_ref.append(pdd_ref)
        if layout != "position":
            R_ref, w_ref, wd_ref = self.orientation(t)
            out.x_err.append(pin.log3(R_ref.dot(pl.rotation.T)))
            out.xd_ref.append(w_ref)
            out.xdd_ref.append(wd_ref)
        rows = self._frame_rows
        out.J.append(ft.J[rows])
        out.Jdot.append(ft.Jdot[rows])

    def _write_pose(self, ft: FrameTerms, t: float, out: RowBuffers) -> None:
        pl = ft.placement
        p_ref, pd_ref, pdd_ref = self.position(t)
        R_ref, w_ref, wd_ref = self.orientation(t)
        out.add(p_ref - pl.translation, pd_ref, pdd_ref, ft.J, ft.Jdot)
        out.x_err.append(pin.log3(R_ref.dot(pl.rotation.T)))
        out.xd_ref.append(w_ref)
        out.xdd_ref.append(wd_ref)

    def row_labels(self) -> list[str]:
        return [f"{self.name}.{a}" for a in self.axes]

    def row_units(self) -> list[str]:
        return ["rad" if a.startswith("r") else "m" for a in self.axes]


def _placement_at(model: RobotModel, frame_id: int, q: np.ndarray) -> pin.SE3:
    data = model.model.createData()
    pin.framesForwardKinematics(model.model, data, q)
    return data.oMf[frame_id].copy()


def _six(task: str, what: str, value: object) -> np.ndarray:
    arr = np.asarray(value, dtype=float) if not isinstance(value, (str, bytes)) else None
    if arr is None or arr.shape != (6,) or not np.isfinite(arr).all():
        raise TaskReferenceError(
            f"task {task!r}: {what} must be 6 finite numbers [linear; angular], got {value!r}"
        )
    return arr
