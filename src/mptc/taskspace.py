"""The task-space stage of the tick: the terms of eqs. (5)-(12) of all task rows at once.

:func:`stacked_task_space` is the numpy implementation; the compiled kernel
(:mod:`mptc.kernel`) computes the same :class:`StackedTaskSpace` (``from_parts``). Both give
the terms the laws need (:class:`mptc.laws.LawRows`): J M^-1, M_k, T_k, Q_k v, T_k tau_g and
the Coriolis action y = M_k^-1 C_k xdot_err.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mptc.linalg import TASK_INERTIA_EPS, _dpotrf, _dtrtri, damped_spd_inverse


@dataclass
class TaskSpace:
    """Task-space terms of one task with Jacobian J (dim x nv): a view of a
    :class:`StackedTaskSpace` (:meth:`StackedTaskSpace.block`).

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


class StackedTaskSpace:
    """The :class:`TaskSpace` terms of several tasks at once, their rows stacked.

    For tasks k = 1..m with row blocks ``bounds[k] = (a, b)`` of the stacked Jacobian J:

    * ``JMinv = J M^-1``, ``T`` (rows of every T_k, eq. 12), ``Qv`` (every Q_k v, eq. 6)
      are row-stacked;
    * ``Li`` is block diagonal: block k is the task's J_k M^-1 J_k^T (the inverse of eq. 9);
    * ``Mk`` is block diagonal: block k is the task's M_k (eq. 9), from one Cholesky solve
      of the block-diagonal Li, with the same conditioning test and damping as
      :func:`mptc.linalg.damped_spd_inverse` applied per block;
    * ``Q = J M^-1 C - Jdot`` (the stacked Q_k of eq. 6) and ``Ck = Mk Q T^T`` (its diagonal
      blocks are the tasks' C_k, eq. 11) are computed on first access: the control tick
      only needs Q applied to a few vectors (:meth:`Q_dot`, see
      :class:`mptc.stack.StackedTerms`).

    ``Lc`` holds the lower Cholesky factors of the Li_k (row-major d_k x d_k blocks, packed
    one after the other) when the compiled kernel computed these terms (it forms the PWOW
    QP cost from them), else None. The kernel gives ``Li`` and ``Mk`` packed the same way;
    they are expanded to the block-diagonal matrices on first access.

    ``T_tau_g`` is T tau_g (eq. 12) and ``coriolis_accel`` the y with C_k xd_err,k = M_k y_k,
    y_k = Q_k T_k^T xd_err,k (eq. 11): only the diagonal blocks of the stacked C act.

    :meth:`block` gives task k's :class:`TaskSpace` (views, no copies).
    """

    __slots__ = (
        "JMinv",
        "_Li",
        "_Mk",
        "_packed",
        "T",
        "Qv",
        "damped",
        "bounds",
        "Lc",
        "T_tau_g",
        "coriolis_accel",
        "_C",
        "_Jdot",
        "_Q",
        "_Ck",
    )

    def __init__(
        self,
        JMinv: np.ndarray,
        Li: np.ndarray,
        Mk: np.ndarray,
        C: np.ndarray,
        Jdot: np.ndarray,
        v: np.ndarray,
        damped: list[bool],
        bounds: list[tuple[int, int]],
        tau_g: np.ndarray,
        xd_err: np.ndarray,
    ) -> None:
        self._Li: np.ndarray | None = Li
        self._Mk: np.ndarray | None = Mk
        self.JMinv, self._C, self._Jdot = JMinv, C, Jdot
        self._packed: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.damped, self.bounds = damped, bounds
        self.T = Mk.dot(JMinv)
        self.Lc: np.ndarray | None = None
        self._Q: np.ndarray | None = None
        self._Ck: np.ndarray | None = None
        self.Qv = JMinv.dot(C.dot(v))
        self.Qv -= Jdot.dot(v)  # eq. (6) applied to v
        self.T_tau_g = self.T.dot(tau_g)
        self.coriolis_accel = coriolis_accel(self, xd_err, bounds)

    @classmethod
    def from_parts(
        cls,
        JMinv: np.ndarray,
        Li_packed: np.ndarray,
        Mk_packed: np.ndarray,
        block_index: np.ndarray,
        T: np.ndarray,
        Qv: np.ndarray,
        T_tau_g: np.ndarray,
        coriolis_accel: np.ndarray,
        C: np.ndarray,
        Jdot: np.ndarray,
        damped: list[bool],
        bounds: list[tuple[int, int]],
        Lc: np.ndarray | None = None,
    ) -> StackedTaskSpace:
        """The same object from terms computed elsewhere (the compiled kernel, mptc.kernel):
        Li and Mk as their task blocks packed, ``block_index`` their flat positions in the
        n x n matrices (:func:`block_index`)."""
        self = cls.__new__(cls)
        self.JMinv, self.T, self.Qv, self.Lc = JMinv, T, Qv, Lc
        self.T_tau_g, self.coriolis_accel = T_tau_g, coriolis_accel
        self._Li = self._Mk = None
        self._packed = (Li_packed, Mk_packed, block_index)
        self._C, self._Jdot, self.damped, self.bounds = C, Jdot, damped, bounds
        self._Q = self._Ck = None
        return self

    @property
    def Li(self) -> np.ndarray:
        """Block-diagonal J_k M^-1 J_k^T (n_T,all x n_T,all)."""
        if self._Li is None:
            self._Li = self._unpacked(0)
        return self._Li

    @property
    def Mk(self) -> np.ndarray:
        """Block-diagonal M_k (eq. 9) (n_T,all x n_T,all)."""
        if self._Mk is None:
            self._Mk = self._unpacked(1)
        return self._Mk

    def _unpacked(self, which: int) -> np.ndarray:
        """Packed blocks ``which`` (0: Li, 1: Mk) as the n x n block-diagonal matrix."""
        assert self._packed is not None
        n = self.T.shape[0]
        out = np.zeros(n * n)
        out[self._packed[2]] = self._packed[which]
        return out.reshape(n, n)

    @property
    def Q(self) -> np.ndarray:
        """J M^-1 C - Jdot (eq. 6, all rows), computed once, on first access."""
        Q = self._Q
        if Q is None:
            Q = self._Q = self.JMinv.dot(self._C)
            Q -= self._Jdot
        return Q

    def Q_dot(self, Z: np.ndarray) -> np.ndarray:
        """Q Z = J M^-1 (C Z) - Jdot Z (without forming Q when it has not been formed)."""
        Q = self._Q
        if Q is not None:
            return Q.dot(Z)
        out = self.JMinv.dot(self._C.dot(Z))
        out -= self._Jdot.dot(Z)
        return out

    @property
    def Ck(self) -> np.ndarray:
        """Mk Q T^T (n_T,all x n_T,all), computed once, on first access."""
        Ck = self._Ck
        if Ck is None:
            Ck = self._Ck = self.Mk.dot(self.Q).dot(self.T.T)
        return Ck

    def block(self, k: int) -> TaskSpace:
        """Task k's terms (views into the stacked arrays)."""
        a, b = self.bounds[k]
        return TaskSpace(
            JMinv=self.JMinv[a:b],
            Li=self.Li[a:b, a:b],
            Mk=self.Mk[a:b, a:b],
            T=self.T[a:b],
            Qv=self.Qv[a:b],
            Ck=self.Ck[a:b, a:b],
            damped=self.damped[k],
        )


def block_index(bounds: list[tuple[int, int]]) -> np.ndarray:
    """Flat positions in an n x n matrix of its diagonal blocks' entries, block after block,
    each row-major: the packing of the compiled kernel's Li, Mk and Lc."""
    n = bounds[-1][1] if bounds else 0
    parts = [((np.arange(a, b)[:, None] * n) + np.arange(a, b)[None, :]).ravel() for a, b in bounds]
    return np.concatenate(parts) if parts else np.zeros(0, dtype=int)


#: cost model of one Cholesky-inverse group of size n [us]: per-call overhead + n^3 term
#: (scipy LAPACK potrf + trtri + U^-1 U^-T on this kind of machine)
_GROUP_COST_CALL = 3.0
_GROUP_COST_CUBIC = 1.8e-4


_GROUPS: dict[tuple[tuple[int, int], ...], list[tuple[int, int, list[int]]]] = {}


def _cholesky_groups(bounds: list[tuple[int, int]]) -> list[tuple[int, int, list[int]]]:
    """Groups of consecutive task blocks (rows a:b, block indices) to invert with one LAPACK
    call each: the partition of least modelled cost (one group unless a large block makes
    splitting cheaper). Cached per row layout. (Gathering non-consecutive small blocks into
    one group costs more in fancy indexing than it saves.)"""
    key = tuple(bounds)
    groups = _GROUPS.get(key)
    if groups is None:
        m = len(bounds)
        best = [0.0] + [math.inf] * m
        prev = [0] * (m + 1)
        for j in range(1, m + 1):
            for i in range(j):
                size = bounds[j - 1][1] - bounds[i][0]
                c = best[i] + _GROUP_COST_CALL + _GROUP_COST_CUBIC * size**3
                if c < best[j]:
                    best[j], prev[j] = c, i
        groups = []
        j = m
        while j > 0:
            i = prev[j]
            groups.append((bounds[i][0], bounds[j - 1][1], list(range(i, j))))
            j = i
        groups.reverse()
        if len(_GROUPS) > 64:
            _GROUPS.clear()
        _GROUPS[key] = groups
    return groups


def stacked_task_space(
    Minv: np.ndarray,
    C: np.ndarray,
    J: np.ndarray,
    Jdot: np.ndarray,
    v: np.ndarray,
    bounds: list[tuple[int, int]],
    mask: np.ndarray,
    tau_g: np.ndarray,
    xd_err: np.ndarray,
    eps_rel: float = TASK_INERTIA_EPS,
    groups: list[tuple[int, int, list[int]]] | None = None,
) -> StackedTaskSpace:
    """:class:`StackedTaskSpace` of the stacked J, Jdot with task row blocks ``bounds``, with
    its ``T_tau_g`` (of the gravity torque ``tau_g``) and ``coriolis_accel`` (of the stacked
    velocity errors ``xd_err``).

    ``mask`` is 1 on the diagonal blocks and 0 elsewhere. The block-diagonal Li is inverted
    through one Cholesky factorisation (or one per group of consecutive blocks when a large
    block makes that cheaper: ``groups``, by default :func:`_cholesky_groups`); a block that
    fails the conditioning test of :func:`mptc.linalg.damped_spd_inverse` (or is not
    positive definite) is redone by that function, so every block gets exactly its damping
    semantics.
    """
    JMinv = J.dot(Minv)
    Li = JMinv.dot(J.T)
    Lb = Li * mask  # block-diagonal part; exact zeros elsewhere
    if groups is None:
        groups = _cholesky_groups(bounds)
    damped = [False] * len(bounds)
    done: set[int] = set()  # blocks already inverted by damped_spd_inverse (test done)
    all_done = False
    if len(groups) == 1:
        # Cholesky Lb = U^T U, then Lb^-1 = U^-1 U^-T (block diagonal, exactly symmetric)
        U, info = _dpotrf(Lb)
        if info == 0:
            Ui, info = _dtrtri(U)
        if info == 0:
            Mk = Ui.dot(Ui.T)
        else:  # some block is not numerically positive definite: per-block damped inverses
            Mk = np.zeros_like(Lb)
            for k, (a, b) in enumerate(bounds):
                Mk[a:b, a:b], damped[k] = damped_spd_inverse(Li[a:b, a:b].copy(), eps_rel)
            all_done = True
    else:
        # the same, group by group (a Cholesky of a block-diagonal matrix is block diagonal):
        # small blocks share one LAPACK call, a large block gets its own (fewer flops)
        Mk = np.zeros(Lb.shape)
        for a, b, ks in groups:
            U, info = _dpotrf(Lb[a:b, a:b])
            if info == 0:
                Ui, info = _dtrtri(U)
            if info == 0:
                Mk[a:b, a:b] = Ui.dot(Ui.T)
            else:
                for k in ks:
                    a2, b2 = bounds[k]
                    Mk[a2:b2, a2:b2], damped[k] = damped_spd_inverse(
                        Li[a2:b2, a2:b2].copy(), eps_rel
                    )
                    done.add(k)
    if not all_done:
        # per block: cond <= trace(Li_k) trace(Li_k^-1), as in damped_spd_inverse. All terms
        # are positive, so trace(Lb) trace(Mk) >= every block's product: one test suffices
        # unless it fails, then each block is tested on its own.
        dl = Lb.diagonal().tolist()
        dm = Mk.diagonal().tolist()
        if sum(dl) * sum(dm) * eps_rel >= 1.0:
            for k, (a, b) in enumerate(bounds):
                if k in done:
                    continue
                if sum(dl[a:b]) * sum(dm[a:b]) * eps_rel >= 1.0:
                    Mk[a:b, a:b], damped[k] = damped_spd_inverse(Li[a:b, a:b].copy(), eps_rel)
    return StackedTaskSpace(JMinv, Lb, Mk, C, Jdot, v, damped, bounds, tau_g, xd_err)


def coriolis_accel(
    ts: StackedTaskSpace, xd_err: np.ndarray, bounds: list[tuple[int, int]]
) -> np.ndarray:
    """y with C_k xd_k = M_k y_k for every task block (eq. 11: C_k = M_k Q_k T_k^T), all
    T_k^T xd_k in one product (column k of X holds task k's rows of xd_err)."""
    n, m = xd_err.shape[0], len(bounds)
    X = np.zeros((n, m))
    for k, (a, b) in enumerate(bounds):
        X[a:b, k] = xd_err[a:b]
    P = ts.Q_dot(ts.T.T.dot(X))
    y = np.empty(n)
    for k, (a, b) in enumerate(bounds):
        y[a:b] = P[a:b, k]
    return y
