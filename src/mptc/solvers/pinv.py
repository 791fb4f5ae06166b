"""Weighted pseudo-inverse solution of the stack, eqs. (34)-(37), for fully actuated robots."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from mptc.errors import ConfigurationError
from mptc.linalg import STACK_EPS, regularized_spd_solve
from mptc.model import DynamicsTerms, RobotModel
from mptc.solvers.solution import Solution

if TYPE_CHECKING:
    from mptc.stack import StackedTerms


class PinvSolver:
    """tau_cmd = (T^T W T)^-1 T^T W f_des (eq. 36), minimising G of eq. (34).

    When the tasks do not cover every DoF, T^T W T is singular: the uncovered directions are
    regularised towards the gravity torque, see :func:`mptc.linalg.regularized_spd_solve`
    (``Solution.regularization`` is rho, 0 when exact).
    """

    contacts: list = []

    def __init__(self, model: RobotModel, eps_rel: float = STACK_EPS) -> None:
        if model.floating_base:
            raise ConfigurationError(
                f"{model.name} has a floating base: the pseudo-inverse solver needs a fully "
                "actuated robot; use the QP solver over torques and contact wrenches (eq. 50)"
            )
        self.model, self.eps_rel = model, float(eps_rel)

    def solve(self, st: StackedTerms, terms: DynamicsTerms, t: float) -> Solution:
        T, W = st.T, st.W
        TW = T.T.dot(W)
        tau, rho = regularized_spd_solve(TW.dot(T), TW.dot(st.f_des), terms.tau_g, self.eps_rel)
        return Solution(tau, tau, regularization=rho)


def tradeoff_matrix(T: np.ndarray, W: np.ndarray, rho: float = 0.0) -> np.ndarray:
    """The task-force trade-off matrix E_T = I - T (T^T W T + rho I)^-1 T^T W of eq. (37).

    ``rho`` is the regularisation the solve used (``ControlResult.regularization``), so E_T
    describes the torque that was commanded also when the tasks do not cover all DoF.
    """
    H = T.T @ W @ T
    if rho > 0.0:
        H = H + rho * np.eye(H.shape[0])
    return np.eye(T.shape[0]) - T @ np.linalg.lstsq(H, T.T @ W, rcond=None)[0]
