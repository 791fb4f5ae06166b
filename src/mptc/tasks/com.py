"""Centre-of-mass task: the CoM position [m] in world axes, any of its axes."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mptc.errors import TaskReferenceError
from mptc.model import RobotModel, centroidal
from mptc.references import Constant, VectorReference
from mptc.tasks.base import ROWS_COM, RowBuffers, RowProgram, Task, checked_vector_reference

_AXES = ("x", "y", "z")


class CoMTask(Task):
    """x_k = com(q) (rows ``axes`` of x, y, z); J_k = J_com, Jdot_k = d/dt J_com from the
    centroidal momentum matrix (h_lin = m J_com v). Default reference: the CoM at
    ``model.q_reference``."""

    def __init__(
        self,
        model: RobotModel,
        reference: VectorReference | None = None,
        axes: Sequence[str] = _AXES,
        name: str = "com",
    ) -> None:
        bad = [a for a in axes if a not in _AXES]
        if bad or not axes or len(set(axes)) != len(axes):
            raise TaskReferenceError(
                f"task {name!r}: axes must be distinct entries of {list(_AXES)}"
            )
        self.name = name
        self.axes = [a for a in _AXES if a in axes]
        self.row_index = np.array([_AXES.index(a) for a in self.axes])
        self.dim = len(self.row_index)
        self._all_axes = self.dim == 3  # rows [0, 1, 2]: no row selection needed
        if reference is None:
            import pinocchio as pin

            reference = Constant(
                pin.centerOfMass(model.model, model.model.createData(), model.q_reference)
            )
        self.set_reference(reference)

    def set_reference(self, reference: object) -> None:
        self.reference = checked_vector_reference(self.name, reference, 3)

    def compiled_rows(self) -> RowProgram:
        return RowProgram(ROWS_COM, tuple(self.row_index.tolist()))

    def reference_pieces(self, t: float) -> Sequence[np.ndarray]:
        return self.reference(t)

    def write_rows(self, model: RobotModel, t: float, out: RowBuffers) -> None:
        ct = centroidal(model)
        x_r, xd_r, xdd_r = self.reference(t)
        if self._all_axes:
            out.add(x_r - ct.com, xd_r, xdd_r, ct.Jcom, ct.Jdot_com)
        else:
            r = self.row_index
            out.add((x_r - ct.com)[r], xd_r[r], xdd_r[r], ct.Jcom[r], ct.Jdot_com[r])

    def row_labels(self) -> list[str]:
        return [f"{self.name}.{a}" for a in self.axes]

    def row_units(self) -> list[str]:
        return ["m"] * self.dim
