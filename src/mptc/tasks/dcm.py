"""DCM tracking task: the linear-momentum task of the walking controller (paper Sec. V-B).

The Divergent Component of Motion xi = c + b c_dot (b = 1/omega = sqrt(z0/g)) obeys
xi_dot = (xi - r_vrp)/b (Englsberger, Ott, Albu-Schaeffer, "Three-Dimensional Bipedal
Walking Control Based on Divergent Component of Motion", IEEE T-RO 31(2), 2015). The
tracking law of that paper commands the virtual repellent point

    r_vrp,cmd = r_vrp,ref + (1 + k_xi b) (xi - xi_ref),

which gives xi_err_dot = -k_xi xi_err, and the CoM acceleration c_ddot = (c - r_vrp,cmd)/b^2.
The task is a CoM task whose rows command exactly that acceleration: x_err = xd_err = 0 and
xdd_ref = c_ddot_cmd, so with the ID law the stack asks for J_com qdd + Jdot_com v = c_ddot_cmd
(the desired linear momentum rate m c_ddot_cmd).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from mptc.model import CentroidalTerms, RobotModel, centroidal
from mptc.reals import DCM_GAIN
from mptc.tasks.base import RowBuffers, Task


class DCMReference(Protocol):
    """What the DCM task needs of a walking plan."""

    b: float

    def dcm(self, t: float) -> tuple[np.ndarray, np.ndarray]: ...

    def vrp(self, t: float) -> np.ndarray: ...


class DCMTask(Task):
    """Track a DCM plan with the law of Englsberger et al. (module docstring); k_xi [1/s] > 0."""

    def __init__(
        self, model: RobotModel, plan: DCMReference, k_xi: float = 3.0, name: str = "dcm"
    ) -> None:
        k_xi = DCM_GAIN.check(k_xi, f"task {name!r}: DCM gain k_xi")
        self.name, self.dim = name, 3
        self.plan, self.k_xi = plan, k_xi
        self._zero = np.zeros(3)

    def _command(
        self, model: RobotModel, t: float
    ) -> tuple[CentroidalTerms, np.ndarray, np.ndarray]:
        """(centroidal terms, c_dot, c_ddot_cmd) of the DCM law (module docstring)."""
        ct = centroidal(model)
        b = self.plan.b
        c, cd = ct.com, ct.Jcom.dot(model.v)
        xi = c + b * cd
        xi_ref, _ = self.plan.dcm(t)
        err = xi - xi_ref
        r_cmd = self.plan.vrp(t) + (1.0 + self.k_xi * b) * err
        return ct, cd, (c - r_cmd) / b**2

    def write_rows(self, model: RobotModel, t: float, out: RowBuffers) -> None:
        """x_err = 0 and xdot_ref = c_dot, so xd_err = c_dot - J_com v = 0 (to round-off):
        only the commanded CoM acceleration xdd_ref acts."""
        ct, cd, cdd = self._command(model, t)
        out.add(self._zero, cd, cdd, ct.Jcom, ct.Jdot_com)

    def row_labels(self) -> list[str]:
        return [f"{self.name}.{a}" for a in "xyz"]

    def row_units(self) -> list[str]:
        return ["m"] * 3
