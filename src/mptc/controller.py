"""Controller: the control tick from state to torques, for fully actuated robots (eq. 36).

    terms  = model.update(q, v)            M, C, tau_g, frames
    tasks  = stack.evaluate(t)             per task: errors, J_k, M_k, T_k, C_k, f_k,des, W_k
    tau    = solve_pinv(tasks)             eq. (36)
    lyap   = lyapunov.commanded(...)       eqs. (26)-(30)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mptc import lyapunov
from mptc.errors import ConfigurationError, SolverError
from mptc.lyapunov import LyapunovSample
from mptc.solvers.pinv import solve_pinv, tradeoff_matrix
from mptc.stack import TaskStack, TaskTerms, stacked


@dataclass
class ControlResult:
    """What one tick produced: torque, per-task terms and the Lyapunov analysis."""

    t: float
    tau: np.ndarray
    tasks: list[TaskTerms]
    lyapunov: LyapunovSample
    regularization: float  # rho of the stack solve; 0 when the tasks cover all DoF

    def stacked(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(T, f_des, W) of eqs. (21), (22), (41)."""
        return stacked(self.tasks)

    def tradeoff_matrix(self) -> np.ndarray:
        """E_T of eq. (37)."""
        T, _, W = self.stacked()
        return tradeoff_matrix(T, W)

    def task(self, name: str) -> TaskTerms:
        for tt in self.tasks:
            if tt.entry.task.name == name:
                return tt
        raise KeyError(name)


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
        tasks = self.stack.evaluate(t)
        tau, rho = solve_pinv(tasks, terms.tau_g, self.stack.user_weighting())
        if not np.isfinite(tau).all():
            raise SolverError(f"t={t:.4f}s: the stack produced non-finite torques {tau.tolist()}")
        return ControlResult(t, tau, tasks, lyapunov.commanded(tasks, tau), rho)
