"""Weighted pseudo-inverse solution of the stack, eqs. (34)-(37), for fully actuated robots."""

from __future__ import annotations

import numpy as np

from mptc.linalg import STACK_EPS, regularized_spd_solve
from mptc.stack import TaskTerms


def solve_pinv(
    terms: list[TaskTerms],
    prior: np.ndarray,
    W_user: np.ndarray | None = None,
    eps_rel: float = STACK_EPS,
) -> tuple[np.ndarray, float]:
    """tau_cmd = (T^T W T)^-1 T^T W f_des (eq. 36), minimising G of eq. (34).

    W is block diagonal (one block per task) unless ``W_user`` is given. When the tasks do
    not cover every DoF, T^T W T is singular: the uncovered directions are regularised
    towards ``prior`` (the gravity torque in :class:`mptc.controller.Controller`), see
    :func:`mptc.linalg.regularized_spd_solve`. Returns (tau_cmd, rho), rho = 0 when exact.
    """
    if W_user is None:
        n = prior.shape[0]
        H = np.zeros((n, n))
        rhs = np.zeros(n)
        for tt in terms:
            TW = tt.ts.T.T.dot(tt.W)
            H += TW.dot(tt.ts.T)
            rhs += TW.dot(tt.f_des)
    else:
        T = np.vstack([tt.ts.T for tt in terms])
        f = np.concatenate([tt.f_des for tt in terms])
        TW = T.T @ W_user
        H = TW @ T
        rhs = TW @ f
    return regularized_spd_solve(H, rhs, prior, eps_rel)


def solve_pinv_stacked(
    T: np.ndarray,
    f_des: np.ndarray,
    W: np.ndarray,
    prior: np.ndarray,
    eps_rel: float = STACK_EPS,
) -> tuple[np.ndarray, float]:
    """Eq. (36) on the stacked rows: tau_cmd = (T^T W T)^-1 T^T W f_des, W (n_T,all)^2.

    The same solution and regularisation as :func:`solve_pinv`, for the block-diagonal W of
    :class:`mptc.stack.StackedTerms` or a user matrix. Returns (tau_cmd, rho).
    """
    TW = T.T.dot(W)
    return regularized_spd_solve(TW.dot(T), TW.dot(f_des), prior, eps_rel)


def tradeoff_matrix(T: np.ndarray, W: np.ndarray, rho: float = 0.0) -> np.ndarray:
    """The task-force trade-off matrix E_T = I - T (T^T W T + rho I)^-1 T^T W of eq. (37).

    ``rho`` is the regularisation the solve used (``ControlResult.regularization``), so E_T
    describes the torque that was commanded also when the tasks do not cover all DoF.
    """
    H = T.T @ W @ T
    if rho > 0.0:
        H = H + rho * np.eye(H.shape[0])
    return np.eye(T.shape[0]) - T @ np.linalg.lstsq(H, T.T @ W, rcond=None)[0]
