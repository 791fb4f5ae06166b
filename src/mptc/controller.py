"""Controller: the control tick from state to torques, for fully actuated robots (eq. 36).

    terms  = model.update(q, v)            M, C, tau_g, frames
    tasks  = stack.evaluate_stacked(t)     all tasks' rows: errors, J, M_k, T_k, C_k, f_k,des, W_k
    tau    = solve_pinv_stacked(...)       eq. (36)
    lyap   = lyapunov.commanded(...)       eqs. (26)-(30)

The per-task :class:`~mptc.stack.TaskTerms` and the Lyapunov sample of a
:class:`ControlResult` are built on first access, from arrays captured at the tick (the tick
itself only needs the stacked rows); their values do not depend on when they are read.
"""

from __future__ import annotations

import math

import numpy as np

from mptc import lyapunov
from mptc.errors import ConfigurationError, SolverError
from mptc.lyapunov import LyapunovSample
from mptc.solvers.pinv import solve_pinv_stacked, tradeoff_matrix
from mptc.stack import StackedTerms, TaskStack, TaskTerms, stacked


class ControlResult:
    """What one tick produced: torque, per-task terms and the Lyapunov analysis.

    Fields: ``t`` [s], ``tau`` [N, Nm], ``tasks`` (list of TaskTerms, stack order),
    ``lyapunov`` (LyapunovSample of eqs. 26-30 for ``tau``), ``regularization`` (rho of the
    stack solve; 0 when the tasks cover all DoF). ``stacked_terms`` holds the stacked rows
    the solver used (None when the result was built from a task list).
    """

    __slots__ = (
        "t",
        "tau",
        "regularization",
        "stacked_terms",
        "_tasks",
        "_lyapunov",
        "_tau_cmd",
        "_W",
    )

    def __init__(
        self,
        t: float,
        tau: np.ndarray,
        tasks: list[TaskTerms] | None = None,
        lyapunov: LyapunovSample | None = None,
        regularization: float = 0.0,
        *,
        stacked_terms: StackedTerms | None = None,
        W: np.ndarray | None = None,
    ) -> None:
        self.t = t
        self.tau = tau
        self.regularization = regularization
        self.stacked_terms = stacked_terms
        self._tasks = tasks
        self._lyapunov = lyapunov
        self._W = W
        # the torque the Lyapunov sample is of (tau may be edited in place by the caller)
        self._tau_cmd = tau.copy() if lyapunov is None and stacked_terms is not None else tau

    @property
    def tasks(self) -> list[TaskTerms]:
        if self._tasks is None:
            if self.stacked_terms is None:
                raise ValueError("ControlResult has neither tasks nor stacked terms")
            self._tasks = self.stacked_terms.task_terms()
        return self._tasks

    @tasks.setter
    def tasks(self, value: list[TaskTerms]) -> None:
        self._tasks = value

    @property
    def lyapunov(self) -> LyapunovSample:
        if self._lyapunov is None:
            if self.stacked_terms is not None:
                self._lyapunov = lyapunov.commanded_stacked(self.stacked_terms, self._tau_cmd)
            else:
                self._lyapunov = lyapunov.commanded(self.tasks, self._tau_cmd)
        return self._lyapunov

    @lyapunov.setter
    def lyapunov(self, value: LyapunovSample) -> None:
        self._lyapunov = value

    def stacked(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(T, f_des, W) of eqs. (21), (22), (41); W is the weighting the solver used
        (the user matrix for a stack built with one)."""
        T, f, W = stacked(self.tasks)
        if self._W is not None:
            W = np.array(self._W, dtype=float)
        return T, f, W

    def tradeoff_matrix(self) -> np.ndarray:
        """E_T of eq. (37)."""
        T, _, W = self.stacked()
        return tradeoff_matrix(T, W, self.regularization)

    def task(self, name: str) -> TaskTerms:
        for tt in self.tasks:
            if tt.entry.task.name == name:
                return tt
        raise KeyError(name)

    def __repr__(self) -> str:
        names = ", ".join(tt.entry.task.name for tt in self.tasks)
        return (
            f"ControlResult(t={self.t!r}, tau={self.tau!r}, regularization="
            f"{self.regularization!r}, tasks=[{names}])"
        )


class Controller:
    """MPTC / ID / PD+ stack controller solved by the weighted pseudo-inverse (eq. 36)."""

    def __init__(self, stack: TaskStack) -> None:
        if stack.model.floating_base:
            raise ConfigurationError(
                f"{stack.model.name} has a floating base: the pseudo-inverse solver needs a fully "
                "actuated robot; use the QP solver over torques and contact wrenches (eq. 50)"
            )
        self.stack = stack
        self.model = stack.model

    def compute(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> ControlResult:
        """Torques tau_cmd for state (q, v) at time t [s]. Raises before returning non-finite torque."""
        terms = self.model.update(q, v)
        st = self.stack.evaluate_stacked(t)
        W_user = self.stack.user_weighting()
        tau, rho = solve_pinv_stacked(
            st.T, st.f_des, st.W if W_user is None else W_user, terms.tau_g
        )
        # the sum is NaN/inf if any entry is (or on overflow: then check exactly)
        if not math.isfinite(sum(tau.tolist())) and not np.isfinite(tau).all():
            raise SolverError(f"t={t:.4f}s: the stack produced non-finite torques {tau.tolist()}")
        return ControlResult(t, tau, None, None, rho, stacked_terms=st, W=W_user)


class QPControlResult(ControlResult):
    """A :class:`ControlResult` of the QP controller: also joint torques, contact wrenches
    (contact frame, stack of ``contacts`` order) and the solver status."""

    __slots__ = ("tau_j", "wrenches", "status", "contacts")

    def __init__(
        self,
        t: float,
        tau: np.ndarray,
        regularization: float,
        *,
        stacked_terms: StackedTerms,
        W: np.ndarray | None,
        tau_j: np.ndarray,
        wrenches: list[np.ndarray],
        status: str,
        contacts: list,
    ) -> None:
        super().__init__(t, tau, None, None, regularization, stacked_terms=stacked_terms, W=W)
        self.tau_j, self.wrenches, self.status, self.contacts = tau_j, wrenches, status, contacts


class QPController:
    """MPTC / ID / hybrid stack solved by the QP of eq. (50) over joint torques and contact
    wrenches, with contact and torque-limit constraints (see :mod:`mptc.solvers.qp`)."""

    def __init__(
        self,
        stack: TaskStack,
        contacts: list,
        *,
        backend: str = "daqp",
        torque_limits: np.ndarray | None = None,
        rigid_contacts: bool = False,
        eps: float = 1e-9,
        warm_start: bool = False,
    ) -> None:
        from mptc.solvers.qp import ContactQP

        self.stack = stack
        self.model = stack.model
        self.qp = ContactQP(
            stack.model,
            contacts,
            backend=backend,
            torque_limits=torque_limits,
            rigid_contacts=rigid_contacts,
            eps=eps,
            warm_start=warm_start,
        )

    @property
    def contacts(self) -> list:
        return self.qp.contacts

    def compute(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> QPControlResult:
        """Joint torques and contact wrenches for state (q, v) at time t [s]; never NaN."""
        terms = self.model.update(q, v)
        st = self.stack.evaluate_stacked(t)
        W_user = self.stack.user_weighting()
        sol = self.qp.solve_stacked(st, terms, t, W_user)
        return QPControlResult(
            t,
            sol.tau,
            0.0,
            stacked_terms=st,
            W=W_user,
            tau_j=sol.tau_j,
            wrenches=sol.wrenches,
            status=sol.status,
            contacts=self.qp.contacts,
        )
