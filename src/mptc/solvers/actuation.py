"""The actuation map of eq. (48): tau = U u, U = [S^T, L_1^T, ..., L_nc^T], u = [tau_j; w]."""

from __future__ import annotations

import numpy as np


class Actuation:
    """U = [S^T, L^T] at one tick: S^T places the n_act joint torques after the n_base
    unactuated coordinates, L (n_w x nv) stacks the contact generators (tau_ext = L^T w).

    ``U`` is formed on first access (the PWOW QP cost and :meth:`tau` need only L).
    """

    __slots__ = ("n_base", "n_act", "L", "_U")

    def __init__(self, n_base: int, n_act: int, L: np.ndarray) -> None:
        self.n_base, self.n_act, self.L = n_base, n_act, L
        self._U: np.ndarray | None = None

    @property
    def n_u(self) -> int:
        return self.n_act + self.L.shape[0]

    @property
    def U(self) -> np.ndarray:
        """U (nv x n_u), eq. (48)."""
        U = self._U
        if U is None:
            nv = self.n_base + self.n_act
            n_u = self.n_u
            U = self._U = np.zeros((nv, n_u))
            # S^T: ones at (n_base + i, i)
            U.ravel()[self.n_base * n_u : nv * n_u : n_u + 1] = 1.0
            U[:, self.n_act :] = self.L.T
        return U

    def times(self, X: np.ndarray) -> np.ndarray:
        """X U (rows x n_u) for X (rows x nv) without forming U: [X S^T, X L^T]."""
        out = np.empty((X.shape[0], self.n_u))
        out[:, : self.n_act] = X[:, self.n_base :]
        if self.L.shape[0]:
            out[:, self.n_act :] = X.dot(self.L.T)
        return out

    def tau(self, u: np.ndarray) -> np.ndarray:
        """tau = S^T tau_j + L^T w (eq. 48) without forming U."""
        n_act = self.n_act
        if self.L.shape[0]:
            tau = self.L.T.dot(u[n_act:])
        else:
            tau = np.zeros(self.n_base + n_act)
        tau[self.n_base :] += u[:n_act]
        return tau
