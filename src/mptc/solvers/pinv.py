"""Weighted pseudo-inverse solution of the stack, eqs. (34)-(37), for fully actuated robots,
within torque and joint limits (a QP with the same cost on the ticks where eq. 36 would
leave them)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from mptc.errors import ConfigurationError
from mptc.linalg import STACK_EPS, regularized_spd_solve
from mptc.model import DynamicsTerms, RobotModel
from mptc.solvers.limits import NO_LIMIT, JointLimits, effort_bounds, solve_bounded_qp
from mptc.solvers.solution import Solution

if TYPE_CHECKING:
    from mptc.stack import StackedTerms


class PinvSolver:
    """tau_cmd = (T^T W T)^-1 T^T W f_des (eq. 36), minimising G of eq. (34), within limits.

    When the tasks do not cover every DoF, T^T W T is singular: the uncovered directions are
    regularised towards the gravity torque, see :func:`mptc.linalg.regularized_spd_solve`
    (``Solution.regularization`` is rho, 0 when exact).

    Limits. ``torque_limits`` (n_act [Nm]; default the model's effort limits, a zero or
    infinite one meaning none; ``False``: no torque limit) and ``joint_limits`` (a
    :class:`~mptc.solvers.limits.JointLimits`: acceleration bounds that keep the joints inside
    their position and velocity limits; default none). Eq. (36) is solved first; only when its
    torque leaves a limit is the problem solved again as a QP with the same cost
    1/2 tau^T (T^T W T + rho I) tau - (T^T W f_des + rho tau_g)^T tau (eq. 34, PWOW's W)
    under the limits (daqp; U = I for a fixed base). Why not always the QP: where no limit
    is active the unconstrained minimiser is the QP's, so the passivity of eq. (36) under
    PWOW (Vdot_cmd_err = 0, eq. 43) is kept exactly there, and the closed-form solve costs a
    fraction of a QP. Where a limit is active the commanded torque is the best one within
    the limits for the same cost; it is no longer eq. (36)'s, so Vdot_cmd_err (eq. 29) may be
    non-zero on those ticks: the Lyapunov log shows it. ``limited_ticks`` counts the ticks
    solved as a QP; if that QP fails (position / velocity bounds that the torque limits cannot
    meet) the joint bounds are dropped (``relaxed_ticks``), and if that fails too eq. (36)'s
    torque is clipped to the limits (``failed_ticks``). The counters count solves (with the
    RK4 simulator, four per control period).
    """

    contacts: list = []

    def __init__(
        self,
        model: RobotModel,
        eps_rel: float = STACK_EPS,
        *,
        torque_limits: np.ndarray | bool | None = None,
        joint_limits: JointLimits | None = None,
    ) -> None:
        if model.floating_base:
            raise ConfigurationError(
                f"{model.name} has a floating base: the pseudo-inverse solver needs a fully "
                "actuated robot; use the QP solver over torques and contact wrenches (eq. 50)"
            )
        self.model, self.eps_rel = model, float(eps_rel)
        if torque_limits is False:
            self.tau_max = np.full(model.n_act, NO_LIMIT)
        else:
            lim = None if torque_limits is None or torque_limits is True else torque_limits
            self.tau_max = effort_bounds(model, lim)  # type: ignore[arg-type]
        self._torque_limited = bool((self.tau_max < NO_LIMIT).any())
        self.joint_limits = joint_limits if joint_limits and joint_limits.n_rows else None
        self.limited_ticks = 0
        self.relaxed_ticks = 0
        self.failed_ticks = 0

    def solve(self, st: StackedTerms, terms: DynamicsTerms, t: float) -> Solution:
        T, W = st.T, st.W
        TW = T.T.dot(W)
        H = TW.dot(T)
        rhs = TW.dot(st.f_des)
        tau, rho = regularized_spd_solve(H, rhs, terms.tau_g, self.eps_rel)
        tau_max, jl = self.tau_max, self.joint_limits
        over = self._torque_limited and bool((np.abs(tau) > tau_max).any())
        if not over and jl is not None:
            m = self.model
            h = terms.C.dot(m.v) + terms.tau_g
            over = jl.violated(terms.Minv.dot(tau - h), m.q, m.v)
        if over and np.isfinite(rho):
            tau = self._limited(H, rhs, rho, terms)
        return Solution(tau, tau, regularization=rho)

    def _limited(
        self, H: np.ndarray, rhs: np.ndarray, rho: float, terms: DynamicsTerms
    ) -> np.ndarray:
        """The QP of the class docstring (joint bounds dropped, then clipping, on failure)."""
        m, tau_max, jl = self.model, self.tau_max, self.joint_limits
        self.limited_ticks += 1
        n = H.shape[0]
        # the pinv's regularisation towards tau_g, and daqp's need of a positive definite H
        reg = rho + 1e-12 * max(float(np.trace(H)) / n, 1e-12)
        Hq = H + reg * np.eye(n)
        g = -(rhs + reg * terms.tau_g)
        if jl is not None:
            h = terms.C.dot(m.v) + terms.tau_g
            A, lo, hi = jl.rows_on_u(terms.Minv, h, None, m.q, m.v)
            x = solve_bounded_qp(Hq, g, -tau_max, tau_max, A, lo, hi)
            if x is not None:
                return x
            self.relaxed_ticks += 1
        x = solve_bounded_qp(Hq, g, -tau_max, tau_max)
        if x is not None:
            return x
        self.failed_ticks += 1
        tau, _ = regularized_spd_solve(H, rhs, terms.tau_g, self.eps_rel)
        return np.clip(tau, -tau_max, tau_max)


def tradeoff_matrix(T: np.ndarray, W: np.ndarray, rho: float = 0.0) -> np.ndarray:
    """The task-force trade-off matrix E_T = I - T (T^T W T + rho I)^-1 T^T W of eq. (37).

    ``rho`` is the regularisation the solve used (``ControlResult.regularization``), so E_T
    describes the torque that was commanded also when the tasks do not cover all DoF.
    """
    H = T.T @ W @ T
    if rho > 0.0:
        H = H + rho * np.eye(H.shape[0])
    return np.eye(T.shape[0]) - T @ np.linalg.lstsq(H, T.T @ W, rcond=None)[0]
