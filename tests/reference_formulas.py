"""The paper's formulas written per task, plainly: the reference the stacked tick is tested
against (tests only; the package computes all tasks at once, see docs/architecture.md)."""

from __future__ import annotations

import numpy as np

from mptc.linalg import STACK_EPS, TASK_INERTIA_EPS, damped_spd_inverse, regularized_spd_solve
from mptc.lyapunov import LyapunovSample
from mptc.model import DynamicsTerms
from mptc.stack import TaskTerms
from mptc.tasks.base import TaskEval
from mptc.taskspace import TaskSpace


def task_space(
    terms: DynamicsTerms,
    J: np.ndarray,
    Jdot: np.ndarray,
    v: np.ndarray,
    Cv: np.ndarray,
    eps_rel: float = TASK_INERTIA_EPS,
) -> TaskSpace:
    """Eqs. (5)-(12) for one task: Li = J M^-1 J^T, Mk = Li^-1 (damped), T = Mk J M^-1,
    Qv = J M^-1 C v - Jdot v, Ck = Mk (J M^-1 C - Jdot) T^T."""
    JMinv = J.dot(terms.Minv)
    Li = JMinv.dot(J.T)
    Mk, damped = damped_spd_inverse(Li, eps_rel)
    T = Mk.dot(JMinv)
    Qv = JMinv.dot(Cv) - Jdot.dot(v)
    Ck = Mk.dot((JMinv.dot(terms.C) - Jdot).dot(T.T))
    return TaskSpace(JMinv, Li, Mk, T, Qv, Ck, damped)


def passive_force(K, D, ts, ev: TaskEval, terms: DynamicsTerms) -> np.ndarray:
    """Eq. (17) for one task."""
    return (
        ts.T @ terms.tau_g + ts.Mk @ (ts.Qv + ev.xdd_ref) + (ts.Ck + D) @ ev.xd_err + K @ ev.x_err
    )


def id_force(kp, kd, ts, ev: TaskEval, terms: DynamicsTerms) -> np.ndarray:
    """Eq. (52) as a force for one task."""
    return ts.T @ terms.tau_g + ts.Mk @ (ts.Qv + ev.xdd_ref + kd @ ev.xd_err + kp @ ev.x_err)


def solve_pinv(
    terms: list[TaskTerms], prior: np.ndarray, W_user=None, eps_rel: float = STACK_EPS
) -> tuple[np.ndarray, float]:
    """Eq. (36) summed task by task (block-diagonal W) or with a user matrix."""
    if W_user is None:
        n = prior.shape[0]
        H, rhs = np.zeros((n, n)), np.zeros(n)
        for tt in terms:
            TW = tt.ts.T.T.dot(tt.W)
            H += TW.dot(tt.ts.T)
            rhs += TW.dot(tt.f_des)
    else:
        T = np.vstack([tt.ts.T for tt in terms])
        f = np.concatenate([tt.f_des for tt in terms])
        TW = T.T @ W_user
        H, rhs = TW @ T, TW @ f
    return regularized_spd_solve(H, rhs, prior, eps_rel)


def commanded(terms: list[TaskTerms], tau_cmd: np.ndarray) -> LyapunovSample:
    """Eqs. (26)-(30) task by task."""
    n = len(terms)
    V_k, psi, des, cmd = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    for i, tt in enumerate(terms):
        ev, law = tt.ev, tt.entry.law
        xd = ev.xd_err
        V_k[i] = 0.5 * xd @ tt.ts.Mk @ xd + 0.5 * ev.x_err @ law.K @ ev.x_err
        psi[i] = tt.entry.weight
        des[i] = -xd @ law.D @ xd
        cmd[i] = xd @ (tt.f_passive - tt.ts.T @ tau_cmd)
    Vdot_des, Vdot_cmd_err = float(psi @ des), float(psi @ cmd)
    return LyapunovSample(
        V_k, psi, float(psi @ V_k), Vdot_des, Vdot_cmd_err, Vdot_des + Vdot_cmd_err, cmd
    )


def actual_rate(terms: list[TaskTerms], qdd: np.ndarray, v: np.ndarray) -> float:
    """The actual Vdot (mptc.lyapunov's docstring) task by task, with Mdot_k = C_k + C_k^T."""
    total = 0.0
    for tt in terms:
        ev, ts, law = tt.ev, tt.ts, tt.entry.law
        xd = ev.xd_err
        xdd_err = ev.xdd_ref - ev.J @ qdd - ev.Jdot @ v
        total += tt.entry.weight * (xd @ ts.Mk @ xdd_err + xd @ ts.Ck @ xd + ev.x_err @ law.K @ xd)
    return float(total)
