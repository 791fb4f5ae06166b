"""Centroidal angular momentum task: a velocity-level task with J_k = A_g,ang (3 x nv).

The task "velocity" is the angular momentum about the CoM, L = A_g,ang v [kg m^2/s]; there is
no task position, so x_err = 0 and only the damping acts: with the ID law (kp arbitrary,
kd = K_L) it commands dL/dt = -K_L L (the usual angular-momentum regularisation); with the
MPTC law the rows are (C_k + D_k) L_err. ``reference``: desired L(t) (default 0).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mptc.model import RobotModel, centroidal
from mptc.references import Constant, VectorReference
from mptc.tasks.base import (
    ROWS_ANGULAR_MOMENTUM,
    RowBuffers,
    RowProgram,
    Task,
    checked_vector_reference,
)


class AngularMomentumTask(Task):
    """Regulate the centroidal angular momentum (see module docstring)."""

    def __init__(
        self,
        model: RobotModel,
        reference: VectorReference | None = None,
        name: str = "angular_momentum",
    ) -> None:
        self.name = name
        self.dim = 3
        self._zero = np.zeros(3)
        self.set_reference(reference if reference is not None else Constant(np.zeros(3)))

    def set_reference(self, reference: object) -> None:
        self.reference = checked_vector_reference(self.name, reference, 3)

    def compiled_rows(self) -> RowProgram:
        return RowProgram(ROWS_ANGULAR_MOMENTUM, (0, 1, 2))

    def reference_pieces(self, t: float) -> Sequence[np.ndarray]:
        return self.reference(t)[:2]

    def write_rows(self, model: RobotModel, t: float, out: RowBuffers) -> None:
        ct = centroidal(model)
        L_ref, Ld_ref, _ = self.reference(t)
        out.add(self._zero, L_ref, Ld_ref, ct.Ag[3:], ct.dAg[3:])

    def row_labels(self) -> list[str]:
        return [f"{self.name}.{a}" for a in ("Lx", "Ly", "Lz")]

    def row_units(self) -> list[str]:
        # no task position (x_err = 0); the velocity error is the momentum's [kg m^2/s]
        return ["kg m^2"] * 3
