"""Weighted pseudo-inverse solution of the stack, eqs. (34)-(37), for fully actuated robots,
within torque and joint limits: the closed form of the tick's problem (:mod:`mptc.formulation`)
where nothing binds, a QP with the same cost where eq. (36) would leave a limit."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from mptc.errors import ConfigurationError
from mptc.formulation import Problem, regularise
from mptc.linalg import STACK_EPS
from mptc.model import DynamicsTerms, RobotModel
from mptc.solvers.actuation import Actuation
from mptc.solvers.ladder import ProblemSolver
from mptc.solvers.limits import NO_LIMIT, JointLimits, effort_bounds
from mptc.solvers.solution import Solution

if TYPE_CHECKING:
    from mptc.stack import StackedTerms


class PinvSolver(ProblemSolver):
    """tau_cmd = (T^T W T)^-1 T^T W f_des (eq. 36), minimising G of eq. (34), within limits.

    The problem (:class:`~mptc.formulation.Problem`, u = tau, U = I) has the cost
    1/2 tau^T (T^T W T + rho I) tau - (T^T W f_des + rho tau_g)^T tau: when the tasks do not
    cover every DoF, T^T W T is singular and the uncovered directions are regularised
    towards the gravity torque (:func:`mptc.formulation.regularise`; ``Solution.regularization``
    is rho, 0 when exact).

    Limits. ``torque_limits`` (n_act [Nm]; default the model's effort limits, a zero or
    infinite one meaning none; ``False``: no torque limit) and ``joint_limits`` (a
    :class:`~mptc.solvers.limits.JointLimits`: acceleration bounds that keep the joints inside
    their position and velocity limits; default none). The closed form (eq. 36) is taken when
    it meets every limit; only when its torque would leave one is the same problem solved as
    a QP under the limits (daqp; :mod:`mptc.solvers.ladder`, which also holds the recovery
    ladder). Why not always the QP: where no limit is active the unconstrained minimiser is
    the QP's, so the passivity of eq. (36) under PWOW (Vdot_cmd_err = 0, eq. 43) is kept
    exactly there, and the closed form costs a fraction of a QP. Where a limit is active the
    commanded torque is the best one within the limits for the same cost; it is no longer
    eq. (36)'s, so Vdot_cmd_err (eq. 29) may be non-zero on those ticks: the Lyapunov log
    shows it. ``limited_ticks`` counts the ticks solved as a QP, ``relaxed`` those solved only
    without the joint bounds, ``failures`` those without any QP solution (the previous
    command held, then the safe command). The counters count solves (with the RK4
    simulator, four per control period).
    """

    def __init__(
        self,
        model: RobotModel,
        eps_rel: float = STACK_EPS,
        *,
        torque_limits: np.ndarray | bool | None = None,
        joint_limits: JointLimits | None = None,
        backend: str = "daqp",
        max_hold: int = 10,
        safe_damping: float = 1.0,
    ) -> None:
        if model.floating_base:
            raise ConfigurationError(
                f"{model.name} has a floating base: the pseudo-inverse solver needs a fully "
                "actuated robot; use the QP solver over torques and contact wrenches (eq. 50)"
            )
        if torque_limits is False:
            tau_max = np.full(model.n_act, NO_LIMIT)
        else:
            lim = None if torque_limits is None or torque_limits is True else torque_limits
            tau_max = effort_bounds(model, lim)  # type: ignore[arg-type]
        super().__init__(
            model.n_act, 0, tau_max, backend=backend, max_hold=max_hold,
            safe_damping=safe_damping, joint_limits=joint_limits,
        )  # fmt: skip
        self.model, self.eps_rel = model, float(eps_rel)
        self._actuation = Actuation(0, model.n_act, np.zeros((0, model.nv)))

    def _torque_limits_changed(self) -> None:
        """The problem's bounds -tau_max <= tau <= tau_max, made once per limit set."""
        self._lb, self._ub = self._tau_min.copy(), self._tau_max.copy()

    @property
    def relaxed_ticks(self) -> int:
        """Ticks solved only once the joint bounds were dropped (``relaxed``, 0.2's name)."""
        return self.relaxed

    @property
    def failed_ticks(self) -> int:
        """Ticks without a QP solution (``failures``, 0.2's name)."""
        return self.failures

    def build(self, st: StackedTerms, terms: DynamicsTerms, t: float) -> Problem:
        """The tick's problem: the stack's cost (:meth:`~mptc.weighting.Weighting.qp_cost`
        with U = I, halved: H = T^T W T, g = -T^T W f_des) regularised towards tau_g, and the
        torque bounds."""
        H, g = st.layout.weighting.qp_cost(st, self._actuation, 0.0)
        H *= 0.5
        g *= 0.5
        reg = regularise(H, g, terms.tau_g, eps_rel=self.eps_rel)
        state = st.state  # the tick's snapshot (StackedTerms makes it)
        return Problem(
            reg.H, reg.g, self._lb, self._ub, self._actuation, state,
            regularization=reg.rho, H_inv=reg.H_inv, backend=st.backend,
        )  # fmt: skip

    def solve(self, st: StackedTerms, terms: DynamicsTerms, t: float) -> Solution:
        p = self.build(st, terms, t)
        if not np.isfinite(p.regularization):  # no task sees anything: the gravity torque
            tau = np.clip(terms.tau_g, self._tau_min, self._tau_max)
            return Solution(tau, tau, regularization=p.regularization, u=tau, actuation=p.actuation)
        return self.solve_problem(p)


def tradeoff_matrix(T: np.ndarray, W: np.ndarray, rho: float = 0.0) -> np.ndarray:
    """The task-force trade-off matrix E_T = I - T (T^T W T + rho I)^-1 T^T W of eq. (37).

    ``rho`` is the regularisation the solve used (``ControlResult.regularization``), so E_T
    describes the torque that was commanded also when the tasks do not cover all DoF.
    """
    H = T.T @ W @ T
    if rho > 0.0:
        H = H + rho * np.eye(H.shape[0])
    return np.eye(T.shape[0]) - T @ np.linalg.lstsq(H, T.T @ W, rcond=None)[0]
