"""Centroidal angular momentum task: a velocity-level task with J_k = A_g,ang (3 x nv).

The task "velocity" is the angular momentum about the CoM, L = A_g,ang v [kg m^2/s]; there is
no task position, so x_err = 0 and only the damping acts: with the ID law (kp arbitrary,
kd = K_L) it commands dL/dt = -K_L L (the usual angular-momentum regularisation); with the
MPTC law the rows are (C_k + D_k) L_err. ``reference``: desired L(t) (default 0).
"""

from __future__ import annotations

import numpy as np

from mptc.model import RobotModel, centroidal
from mptc.references import Constant, VectorReference
from mptc.tasks.base import Task, TaskEval, checked_vector_reference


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

    def evaluate(self, model: RobotModel, t: float) -> TaskEval:
        ct = centroidal(model)
        L_ref, Ld_ref, _ = self.reference(t)
        J = ct.Ag[3:]
        return TaskEval(
            x_err=self._zero,
            xd_err=L_ref - J.dot(model.v),
            xd_ref=L_ref,
            xdd_ref=Ld_ref,
            J=J,
            Jdot=ct.dAg[3:],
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
        ct = centroidal(model)
        L_ref, Ld_ref, _ = self.reference(t)
        x_err.append(self._zero)
        xd_ref.append(L_ref)
        xdd_ref.append(Ld_ref)
        J.append(ct.Ag[3:])
        Jdot.append(ct.dAg[3:])

    def row_labels(self) -> list[str]:
        return [f"{self.name}.{a}" for a in ("Lx", "Ly", "Lz")]
