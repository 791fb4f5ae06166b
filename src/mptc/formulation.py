"""The tick's problem: one object built from the stack, its weighting, the contacts and the
limits (as TSID's ``computeProblemData``), solved in closed form when nothing binds and by a
QP otherwise (:mod:`mptc.solvers.ladder`).

    minimise_u   1/2 u^T H u + g^T u                       cost of eqs. (34) / (50), regularised
    subject to   lb <= u <= ub                               torque limits (simple bounds)
                 lower <= A u <= upper                       contact rows G w <= h, joint-limit rows
                 A_eq u = b_eq                               rigid contacts (optional)

with tau = U u (eq. 48; U = I for a fixed base, where u = tau). Both solvers build this one
object: :class:`~mptc.solvers.PinvSolver` (fixed base, u = tau) and
:class:`~mptc.solvers.QPSolver` (u = [tau_j; w]). The cost is the stack's, from
:meth:`mptc.weighting.Weighting.qp_cost` (H = 2 T_u^T W T_u, g = -2 T_u^T W f_des); the
regularisation is :func:`regularise`'s, the only one.

**Closed form.** Without equality rows the unconstrained minimiser is u* = -H^-1 g; for a
fixed base with the stack's weighting this is the weighted pseudo-inverse of eq. (36). A
convex QP whose unconstrained minimiser meets every bound and row has it as its optimum, so
:func:`closed_form` returns u* when it is feasible (to ``FEASIBILITY_TOL``) and None when some
bound or row would be violated: that test, on the solution itself, is how "no constraint is
active" is detected, and only then is a QP solved. Where nothing binds the command is
therefore exactly eq. (36) (passivity of eq. 43 kept, Vdot_cmd_err = 0 under PWOW); where a
limit binds it is the best command within the limits for the same cost.

**Snapshot.** :class:`TickState` is the tick's state (q, v, t and the model's terms),
copied once when the rows are stacked (:class:`mptc.stack.StackedTerms`); the solvers read
it instead of the model's mutable fields.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from mptc.linalg import _cholesky_inverse, _dposv, _trace
from mptc.solvers.actuation import Actuation

if TYPE_CHECKING:
    from mptc.backends import Backend
    from mptc.model import DynamicsTerms

#: a bound or row is violated when it is exceeded by more than this (absolute, in its units)
FEASIBILITY_TOL = 1e-9

#: [N, Nm] the simple bound of the QP's wrench entries of u: no physical limit (the contact
#: rows limit them), only a box that keeps the problem bounded
WRENCH_BOUND = 1e6


@dataclass(frozen=True)
class TickState:
    """The tick's state: q (nq), v (nv) [read-only copies], t [s], the model's terms."""

    q: np.ndarray
    v: np.ndarray
    t: float
    terms: DynamicsTerms

    @classmethod
    def of(cls, q: np.ndarray, v: np.ndarray, t: float, terms: DynamicsTerms) -> TickState:
        q, v = q.copy(), v.copy()
        q.setflags(write=False)
        v.setflags(write=False)
        return cls(q, v, t, terms)

    @property
    def bias(self) -> np.ndarray:
        """h = C v + tau_g (eq. 1), computed once per tick."""
        h = self.__dict__.get("_bias")
        if h is None:
            h = self.terms.C.dot(self.v) + self.terms.tau_g
            object.__setattr__(self, "_bias", h)
        return h


@dataclass
class Regularised:
    """H + rho I and the matching g (towards ``prior``): the output of :func:`regularise`.

    ``H_inv`` is (H + rho I)^-1 when the conditioning test computed it (the closed form is
    then one product), else None."""

    H: np.ndarray
    g: np.ndarray
    rho: float
    H_inv: np.ndarray | None = None


def regularise(
    H: np.ndarray,
    g: np.ndarray,
    prior: np.ndarray | None,
    *,
    eps_rel: float = 0.0,
    eps_floor: float = 0.0,
) -> Regularised:
    """The problem's regularisation R = rho I, pulling u towards ``prior`` (None: 0).

    Cost 1/2 u^T H u + g^T u + rho/2 |u - prior|^2, so H -> H + rho I, g -> g - rho prior.

    * ``eps_floor`` > 0 (the QP over torques and wrenches): rho = eps_floor tr(H)/n_u always,
      a tiny strictly convexifying term that picks the smallest-norm u among equally good
      ones (the internal force between two feet, which no task sees).
    * else ``eps_rel`` (the fixed-base stack): rho = 0 whenever cond(H) < 1/eps_rel (exact
      eq. 36: the tasks cover every DoF); as H loses rank rho grows continuously to
      eps_rel lambda_max(H), so directions no task covers are pulled to ``prior`` (the gravity
      torque) instead of giving NaN or inf. rho = inf when H has no finite positive
      eigenvalue (then u = prior).
    """
    n = H.shape[0]
    if eps_floor > 0.0:
        rho = eps_floor * max(_trace(H) / n, 1e-12)
        Hr = H.copy()
        Hr.ravel()[:: n + 1] += rho
        gr = g if prior is None else g - rho * prior
        return Regularised(Hr, gr, rho)
    inv = _cholesky_inverse(H)
    if inv is not None and _trace(H) * _trace(inv) * eps_rel < 1.0:
        return Regularised(H, g, 0.0, inv)
    sigma = np.linalg.eigvalsh(0.5 * (H + H.T))
    smax = max(float(sigma[-1]), 0.0)
    if smax == 0.0 or not math.isfinite(smax):
        return Regularised(H, g, math.inf)
    eps = eps_rel * smax
    smin = max(float(sigma[0]), 0.0)
    rho = 0.0 if smin >= eps else eps * (1.0 - (smin / eps) ** 2)
    # eigenvalues below zero are round-off: the regularised matrix is at least rho I
    rho_eff = rho + max(-float(sigma[0]), 0.0)
    Hr = H.copy()
    Hr.ravel()[:: n + 1] += rho_eff
    gr = g if prior is None else g - rho_eff * prior
    return Regularised(Hr, gr, rho)


@dataclass
class Problem:
    """min 1/2 u^T H u + g^T u  s.t.  lb <= u <= ub,  lower <= A u <= upper,  A_eq u = b_eq.

    ``H``, ``g`` are regularised (:func:`regularise`, ``regularization`` is its rho, ``H_inv``
    the inverse when known). ``A`` holds the contact rows first (``n_contact_rows`` of them,
    G w <= h: ``lower`` -inf there) and then any joint-limit rows (``limit_rows`` says how
    many; the solver may add or drop them, see :mod:`mptc.solvers.ladder`). ``actuation``
    maps u to tau, ``state`` is the tick's :class:`TickState`.

    ``stacked`` (optional, a builder's speed-up): the buffers ``(lo, hi)`` of which ``lb``,
    ``lower`` and ``ub``, ``upper`` are views, lo = [lb; lower], hi = [ub; upper]; then
    :meth:`bounds_of_rows` (the feasibility checks, daqp) concatenates nothing.
    """

    H: np.ndarray
    g: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    actuation: Actuation
    state: TickState | None = None
    A: np.ndarray | None = None
    lower: np.ndarray | None = None
    upper: np.ndarray | None = None
    A_eq: np.ndarray | None = None
    b_eq: np.ndarray | None = None
    regularization: float = 0.0
    H_inv: np.ndarray | None = field(default=None, repr=False)
    #: joint-limit rows lo <= A_lim u <= hi (None: none); kept apart from the contact rows
    A_lim: np.ndarray | None = None
    lo_lim: np.ndarray | None = None
    hi_lim: np.ndarray | None = None
    #: the tick's backend (:mod:`mptc.backends`): the joint-limit checks run on it
    backend: Backend | None = None
    #: (lo, hi) with lb, lower views of lo and ub, upper of hi (see the class docstring)
    stacked: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)

    @property
    def n_u(self) -> int:
        return self.H.shape[0]

    @property
    def t(self) -> float:
        return 0.0 if self.state is None else self.state.t

    @property
    def terms(self) -> DynamicsTerms | None:
        return None if self.state is None else self.state.terms

    def without_joint_limits(self) -> Problem:
        """The same problem without its joint-limit rows."""
        out = Problem(**{k: getattr(self, k) for k in self.__dataclass_fields__})
        out.A_lim = out.lo_lim = out.hi_lim = None
        return out

    def bounds_of_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) of [u; A u], the simple bounds then the contact rows (not the joint-limit
        rows), one vector each: [lb; lower], [ub; upper] (``stacked`` when it holds them)."""
        st = self.stacked
        A, lo, up = self.A, self.lower, self.upper
        if A is None or lo is None or up is None:
            return self.lb, self.ub
        if st is not None and self.lb.base is lo.base is st[0] and self.ub.base is up.base is st[1]:
            return st
        return np.concatenate((self.lb, lo)), np.concatenate((self.ub, up))

    def with_rows(self, u: np.ndarray) -> np.ndarray:
        """[u; A u]: what :meth:`bounds_of_rows` bounds."""
        A = self.A
        if A is None or self.lower is None or self.upper is None:
            return u
        n = u.shape[0]
        x = np.empty(n + A.shape[0])
        x[:n] = u
        np.dot(A, u, out=x[n:])
        return x

    def rows(self) -> tuple[np.ndarray | None, np.ndarray | None, np.ndarray | None]:
        """(A, lower, upper) of every inequality row: contact rows, then joint-limit rows."""
        if self.A_lim is None or self.lo_lim is None or self.hi_lim is None:
            return self.A, self.lower, self.upper
        if self.A is None or self.lower is None or self.upper is None:
            return self.A_lim, self.lo_lim, self.hi_lim
        return (
            np.vstack((self.A, self.A_lim)),
            np.concatenate((self.lower, self.lo_lim)),
            np.concatenate((self.upper, self.hi_lim)),
        )


def unconstrained_minimiser(p: Problem) -> np.ndarray | None:
    """u* = -H^-1 g (None when H is not numerically positive definite): one LAPACK posv."""
    if p.H_inv is not None:
        return -p.H_inv.dot(p.g)
    _, u, info = _dposv(p.H, p.g)
    if info != 0:
        return None
    u *= -1.0
    return u


def violates(p: Problem, u: np.ndarray, tol: float = FEASIBILITY_TOL) -> bool:
    """Whether ``u`` leaves a bound or an inequality row of ``p`` (its joint-limit rows
    excepted: the solver checks those on the state they lead to) by more than ``tol``: one
    check of [u; A u] against its bounds (:meth:`Problem.bounds_of_rows`)."""
    lo, hi = p.bounds_of_rows()
    x = p.with_rows(u)
    return bool(_count((x < lo - tol) | (x > hi + tol)))


_count = np.count_nonzero  # of a bool array, in C (.any() runs a Python wrapper: ~1 us)


def closed_form(p: Problem) -> np.ndarray | None:
    """The unconstrained minimiser when it is the problem's solution (module docstring):
    no equality rows, and it meets every bound and row; else None (a QP is needed)."""
    if p.A_eq is not None:
        return None
    u = unconstrained_minimiser(p)
    # a finite sum proves every entry finite (NaN/inf propagate; an overflowing sum of
    # finite entries is rejected too, and such a u leaves the bounds anyway)
    if u is None or not math.isfinite(sum(u.tolist())) or violates(p, u):
        return None
    return u


__all__ = [
    "FEASIBILITY_TOL",
    "Problem",
    "Regularised",
    "TickState",
    "closed_form",
    "regularise",
    "unconstrained_minimiser",
    "violates",
]
