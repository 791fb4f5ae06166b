"""Task-space dynamics quantities of eqs. (5)-(12) for one task at one state."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mptc.linalg import TASK_INERTIA_EPS, damped_spd_inverse
from mptc.model import DynamicsTerms


@dataclass
class TaskSpace:
    """Task-space terms of a task with Jacobian J (dim x nv).

    Li = J M^-1 J^T (the inverse of eq. 9), Mk = Li^-1 (eq. 9, damped near singularities,
    see :func:`mptc.linalg.damped_spd_inverse`), T = Mk J M^-1 (eq. 12), JMinv = J M^-1,
    Qv = Q_k v with Q_k = J M^-1 C - Jdot (eq. 6), Ck = Mk Q_k T^T (eq. 11).
    """

    JMinv: np.ndarray
    Li: np.ndarray
    Mk: np.ndarray
    T: np.ndarray
    Qv: np.ndarray
    Ck: np.ndarray
    damped: bool


def task_space(terms: DynamicsTerms, J: np.ndarray, Jdot: np.ndarray, v: np.ndarray,
               Cv: np.ndarray, eps_rel: float = TASK_INERTIA_EPS) -> TaskSpace:
    """Compute :class:`TaskSpace` for J, Jdot at the state whose terms are given (Cv = C v)."""
    JMinv = J @ terms.Minv
    Li = JMinv @ J.T
    Mk, damped = damped_spd_inverse(Li, eps_rel)
    T = Mk @ JMinv
    Qv = JMinv @ Cv - Jdot @ v
    Ck = Mk @ ((JMinv @ terms.C - Jdot) @ T.T)
    return TaskSpace(JMinv=JMinv, Li=Li, Mk=Mk, T=T, Qv=Qv, Ck=Ck, damped=damped)
