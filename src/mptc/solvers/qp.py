"""QP over joint torques and contact wrenches, eqs. (48)-(50), for floating-base robots.

    minimise_u   1/2 u^T (T_u^T W T_u + R) u - f_des^T W T_u u          (eq. 50)
    subject to   contact constraints G_c w_c <= h_c(s_c)                 (friction, CoP, f_z bounds)
                 -tau_max <= tau_j <= tau_max                             (joint torque limits)
                 [optional] qdd_lo <= (M^-1 (U u - C v - tau_g))_j <= qdd_hi   (joint limits)
                 [optional] J_c qdd + Jdot_c v = 0 for fully active contacts (rigid contacts)

with u = [tau_j; w_1; ...; w_nc], tau = U u, U = [S^T, L_1^T, ..., L_nc^T] (eq. 48),
T_u = T U (eq. 24), and the stack's rows and weighting (PWOW by default; the cost comes from
:meth:`mptc.weighting.Weighting.qp_cost`). R = eps (tr(H)/n_u) I is a small documented
regularisation (eps = 1e-9 by default) that makes the problem strictly convex: it picks the
smallest-norm u among equally good ones (e.g. the internal force between two feet, which no
task sees). With no active inequality and a fully actuated robot the QP returns the
pseudo-inverse solution.

:meth:`QPSolver.build` builds the problem (:class:`QPProblem`) from the stack's rows and the
contacts (each contact gives its generator L and constraints G, h); :meth:`QPSolver.solve`
solves it with one path per backend:

* ``daqp`` (default, dual active set; fastest here): ``daqp.solve`` called directly with the
  arrays ``qpsolvers`` would pass it (torque limits as simple bounds, then the contact rows,
  then any rigid-contact equality rows). ``warm_start=True`` starts it from the previous
  tick's active set (retried cold if that fails): fewer iterations, not less time here
  (daqp's setup dominates), so it is off by default.
* ``proxqp`` through ``qpsolvers``.

When the backend fails, a recovery ladder runs (never NaN, never an unbounded hold):

1. the same problem with the other backend (``daqp`` <-> ``proxqp``, when installed: proxqp
   comes with the ``proxqp`` extra; without it this rung is skipped):
   status "recovered (other backend)", counted in ``recoveries``;
2. the previous QP command, held for at most ``max_hold`` consecutive ticks (default 10):
   status "failed (holding previous command)";
3. the safe command: gravity compensation with joint damping, tau_j = tau_g,j - d_safe v_j
   (d_safe [Nms/rad], default 1), clipped to the torque limits, no contact wrench: status
   "failed (safe command)". The first tick, with nothing to hold, goes here directly.

With ``joint_limits`` (a :class:`~mptc.solvers.limits.JointLimits`) the acceleration
bounds that keep the joints inside their position and velocity limits are rows of the
problem (after the contact rows), added only on ticks where the solution without them
leaves the bounds (:meth:`QPSolver.solve`). When the problem with them fails on both backends, it is
solved once more without them before the ladder goes on (status "recovered (joint limits
relaxed)", counted in ``recoveries`` and ``relaxed``).

``failures`` counts the ticks without a QP solution (rungs 2 and 3), ``max_consecutive``
the longest run of them; the first failure of a solver prints one line on stderr with the
backend's reason and the time.
"""

from __future__ import annotations

import math
import sys
from ctypes import c_int
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from mptc.contacts import Contact
from mptc.errors import ConfigurationError, MissingExtraError
from mptc.extras import missing
from mptc.model import DynamicsTerms, RobotModel
from mptc.solvers.actuation import Actuation
from mptc.solvers.limits import JointLimits
from mptc.solvers.solution import Solution

if TYPE_CHECKING:
    from mptc.stack import StackedTerms

BACKENDS = ("daqp", "proxqp")
#: iteration cap of proxqp (as backend or as the fallback of the recovery ladder)
PROXQP_MAX_ITER = 5000

#: lower bound daqp (and qpsolvers' daqp wrapper) uses for one-sided rows
_DAQP_NO_LOWER = -1e30
#: daqp's constraint ``sense`` flags: active (a warm start), at the lower bound, immutable
_DAQP_ACTIVE, _DAQP_LOWER, _DAQP_IMMUTABLE = 1, 2, 4
#: bound on the wrench entries of u (they are limited by the contact rows)
_BIG = 1e6


@dataclass
class QPProblem:
    """min 1/2 u^T H u + g^T u  s.t.  lb <= u <= ub,  G u <= h,  A_eq u = b_eq.

    ``upper`` = [ub; h] and ``lower`` = [lb; -inf] are daqp's bound vectors (the first n_u
    entries bound u itself); ``G`` (or None) the contact rows. ``actuation`` maps u to tau.
    """

    H: np.ndarray
    g: np.ndarray
    G: np.ndarray | None
    upper: np.ndarray
    lower: np.ndarray
    A_eq: np.ndarray | None
    b_eq: np.ndarray | None
    actuation: Actuation
    terms: DynamicsTerms | None = None  # the state's terms (the safe command needs them)
    t: float = 0.0
    #: joint-limit rows lo <= A u <= hi (None: none)
    A_lim: np.ndarray | None = None
    lo_lim: np.ndarray | None = None
    hi_lim: np.ndarray | None = None

    def without_joint_limits(self) -> QPProblem:
        """The same problem without its joint-limit rows."""
        return QPProblem(
            self.H,
            self.g,
            self.G,
            self.upper,
            self.lower,
            self.A_eq,
            self.b_eq,
            self.actuation,
            self.terms,
            self.t,
        )

    @property
    def n_u(self) -> int:
        return self.H.shape[0]

    @property
    def h(self) -> np.ndarray:
        return self.upper[self.n_u :]


class QPSolver:
    """The QP of eq. (50) for a model with a floating base (or a fixed one, U = I)."""

    def __init__(
        self,
        model: RobotModel,
        contacts: list[Contact],
        *,
        backend: str = "daqp",
        torque_limits: np.ndarray | None = None,
        rigid_contacts: bool = False,
        eps: float = 1e-9,
        warm_start: bool = False,
        max_hold: int = 10,
        safe_damping: float = 1.0,
        joint_limits: JointLimits | None = None,
    ) -> None:
        if backend not in BACKENDS:
            raise ConfigurationError(f"unknown QP backend {backend!r}; use one of {BACKENDS}")
        if not backend_installed(backend):
            raise MissingExtraError("the proxqp QP backend (qpsolvers and ProxSuite)", "proxqp")
        names = [c.name for c in contacts]
        if len(set(names)) != len(names):
            raise ConfigurationError(f"contact names must be unique, got {names}")
        self.model = model
        self.contacts = list(contacts)
        self.backend = backend
        self.rigid_contacts = rigid_contacts
        self.eps = float(eps)
        lim = model.effort_limit if torque_limits is None else np.asarray(torque_limits, float)
        if lim.shape != (model.n_act,) or (lim <= 0).any():
            raise ConfigurationError(
                f"torque limits must be {model.n_act} positive values [Nm], got {lim.tolist()}"
            )
        self.tau_max = lim
        self.joint_limits = joint_limits if joint_limits and joint_limits.n_rows else None
        self.relaxed = 0  # ticks solved only once the joint-limit rows were dropped
        # joint-limit rows put into the next tick's problem from the start (binding last tick)
        self._limit_rows = np.zeros(self.joint_limits.n_rows if self.joint_limits else 0, bool)
        self.n_u = model.n_act + sum(c.dim for c in contacts)
        self.lb = np.concatenate((-lim, np.full(self.n_u - model.n_act, -_BIG)))
        self.ub = -self.lb
        self.warm_start = bool(warm_start)  # daqp only (module docstring)
        if int(max_hold) < 0 or not (np.isfinite(safe_damping) and safe_damping >= 0):
            raise ConfigurationError(
                f"max_hold must be >= 0 ticks and safe_damping >= 0 Nms/rad, got {max_hold}, "
                f"{safe_damping}"
            )
        self.max_hold, self.safe_damping = int(max_hold), float(safe_damping)
        #: the backend of recovery rung 1 (module docstring), None when not installed
        self.fallback = next((b for b in BACKENDS if b != backend and backend_installed(b)), None)
        self.failures = 0  # ticks without a QP solution
        self.recoveries = 0  # ticks solved by the fallback backend
        self.consecutive = self.max_consecutive = 0
        self.last_failure = ""  # the backend's reason of the last failure
        self._warned = False
        self._last: np.ndarray | None = None
        if backend == "daqp":
            import daqp

            self._daqp_solve = daqp.solve
        # contact rows G u <= h: G rebuilt only when a contact returns another matrix; the
        # bound vectors [ub; h] / [lb; -inf] are kept and h is written in place every tick
        self._G: np.ndarray | None = None
        self._G_key: list[np.ndarray] = []
        self._upper, self._lower = self.ub.copy(), self.lb.copy()
        self._sense = np.zeros(self.n_u, dtype=c_int)
        self._released: list[bool] = []  # per contact: its wrench fixed to 0 by the bounds
        self._L_empty = np.zeros((0, model.nv))

    # ------------------------------------------------------------------ building
    def actuation(self) -> Actuation:
        """U = [S^T, L_1^T, ...] (eq. 48) at the last model update, from the contacts' L."""
        m = self.model
        cs = self.contacts
        L = np.concatenate([c.generator(m) for c in cs]) if cs else self._L_empty
        return Actuation(m.n_base, m.n_act, L)

    def build(self, st: StackedTerms, terms: DynamicsTerms, t: float) -> QPProblem:
        """The problem of eq. (50) at time t for the stack's rows ``st``."""
        act = self.actuation()
        H, g = st.layout.weighting.qp_cost(st, act, self.eps)
        G, active = self._contact_rows(t)
        A_eq = b_eq = None
        if self.rigid_contacts and active:
            A_eq, b_eq = self._rigid_contact_rows(active, act.U, terms)
        return QPProblem(H, g, G, self._upper, self._lower, A_eq, b_eq, act, terms, t)

    def add_joint_limit_rows(self, p: QPProblem, mask: np.ndarray | None = None) -> None:
        """Set the joint-limit rows of ``p`` (:meth:`JointLimits.rows_on_u`; ``mask``: only
        those rows) at the state of the last model update."""
        jl, m, terms = self.joint_limits, self.model, p.terms
        assert jl is not None and terms is not None
        h = terms.C.dot(m.v) + terms.tau_g
        act = p.actuation
        U = act.U if (m.n_base or act.L.shape[0]) else None
        p.A_lim, p.lo_lim, p.hi_lim = jl.rows_on_u(terms.Minv, h, U, m.q, m.v, mask)

    def joint_limit_excess(self, p: QPProblem, u: np.ndarray) -> np.ndarray:
        """Per joint-limit row, how far the qdd of ``u`` leaves its bounds
        (:meth:`JointLimits.excess`: > 0 beyond)."""
        jl, m, terms = self.joint_limits, self.model, p.terms
        assert jl is not None and terms is not None
        qdd = terms.Minv.dot(p.actuation.tau(u) - terms.C.dot(m.v) - terms.tau_g)
        return jl.excess(qdd, m.q, m.v)

    def _contact_rows(self, t: float) -> tuple[np.ndarray | None, list[Contact]]:
        """G (rebuilt when a contact's constraints come with another matrix) with the current
        h written into the bound vector; the fully active contacts.

        A released contact (s = 0) has its wrench fixed to zero by the simple bounds of its
        entries of u, its rows made inactive (h = +big): as rows, w = 0 would be the
        intersection of many degenerate constraints (0 <= f_z <= 0 and a cone of zero width),
        on which daqp's active set reports infeasibility (exitflag -1) at feasible problems."""
        full = self._fill_rows(t, check=True)
        if full is None:  # a contact gave another matrix: rebuild G and the bound vectors
            self._build_rows([c.constraints(c.activation(t))[0] for c in self.contacts])
            full = self._fill_rows(t, check=False)
            assert full is not None
        return self._G, full

    def _fill_rows(self, t: float, check: bool) -> list[Contact] | None:
        """Write every contact's h (and the bounds of released wrenches); the fully active
        contacts, or None when ``check`` finds a contact matrix that is not the cached one."""
        full: list[Contact] = []
        key, up, lo, was = self._G_key, self._upper, self._lower, self._released
        if check and len(key) != len(self.contacts):
            return None
        r, i = self.n_u, self.model.n_act
        for k, c in enumerate(self.contacts):
            s = c.activation(t)
            if s >= 1.0:
                full.append(c)
            Gc, hc = c.constraints(s)
            if check and Gc is not key[k]:
                return None
            n = hc.shape[0]
            rel = s <= 0.0
            up[r : r + n] = _BIG if rel else hc
            if rel is not was[k]:
                was[k] = rel
                up[i : i + c.dim] = 0.0 if rel else _BIG
                lo[i : i + c.dim] = 0.0 if rel else -_BIG
            r += n
            i += c.dim
        return full

    def _build_rows(self, blocks: list[np.ndarray]) -> None:
        n_ineq = sum(b.shape[0] for b in blocks)
        G = np.zeros((n_ineq, self.n_u))
        r, i = 0, self.model.n_act
        for c, Gc in zip(self.contacts, blocks, strict=True):
            if Gc.ndim != 2 or Gc.shape[1] != c.dim:
                raise ConfigurationError(
                    f"contact {c.name!r}: constraints() must give G with {c.dim} columns, "
                    f"got shape {Gc.shape}"
                )
            G[r : r + Gc.shape[0], i : i + c.dim] = Gc
            r += Gc.shape[0]
            i += c.dim
        m = self.n_u + n_ineq
        self._upper = np.concatenate((self.ub, np.zeros(n_ineq)))
        self._lower = np.concatenate((self.lb, np.full(n_ineq, _DAQP_NO_LOWER)))
        self._G = G if blocks else None
        self._G_key = list(blocks)
        self._released = [False] * len(blocks)  # the new bound vectors: no wrench fixed
        self._sense = np.zeros(m, dtype=c_int)

    def _rigid_contact_rows(
        self, contacts: list[Contact], U: np.ndarray, terms: DynamicsTerms
    ) -> tuple[np.ndarray, np.ndarray]:
        """J_c M^-1 U u = J_c M^-1 (C v + tau_g) - Jdot_c v: the contacts do not accelerate."""
        m = self.model
        rows_A, rows_b = [], []
        h = terms.C.dot(m.v) + terms.tau_g
        for c in contacts:
            ft = m.frame(c.frame_id)
            J, Jd = ft.J[: c.dim], ft.Jdot[: c.dim]
            JMinv = J.dot(terms.Minv)
            rows_A.append(JMinv.dot(U))
            rows_b.append(JMinv.dot(h) - Jd.dot(m.v))
        return np.vstack(rows_A), np.concatenate(rows_b)

    # ------------------------------------------------------------------ solving
    def solve(self, st: StackedTerms, terms: DynamicsTerms, t: float) -> Solution:
        """Build and solve eq. (50) at time t; a failed solve holds the last command.

        With ``joint_limits`` only the rows that can matter enter the problem: those that
        were binding on the last tick; when the solution leaves the bounds of other joints,
        their rows are added and it is solved again (twice at most, then with all rows). An
        optimum of a problem with fewer rows that meets every bound is the full problem's,
        so this is exact; a robot away from its limits pays one check, one resting at a
        limit (a gripper closed at its stop) one row (kept while the joint is within 1e-3
        of its bound)."""
        p = self.build(st, terms, t)
        jl = self.joint_limits
        if jl is None:
            return self.solve_problem(p)
        mask = self._limit_rows
        if mask.any():
            self.add_joint_limit_rows(p, mask)
        for _ in range(2):
            u = self._solve_with(self.backend, p)
            if u is None:
                break
            ex = self.joint_limit_excess(p, u)
            new = (ex > 1e-9) & ~mask
            if not new.any():
                # keep the rows at or near (1e-3 rad, rad/s) their bound for the next tick:
                # a joint resting at its stop keeps its row rather than re-adding it
                self._limit_rows = mask & (ex > -1e-3)
                return self._accept(p, u, "ok")
            mask = mask | new
            self.add_joint_limit_rows(p, mask)
        self._limit_rows = np.zeros(jl.n_rows, dtype=bool)
        self.add_joint_limit_rows(p)
        return self.solve_problem(p)

    def solve_problem(self, p: QPProblem) -> Solution:
        """Solve a built problem; a failure goes down the recovery ladder (module docstring)."""
        u = self._solve_with(self.backend, p)
        status = "ok"
        if u is None and self.fallback is not None:
            primary = self.last_failure
            u = self._solve_with(self.fallback, p)
            if u is not None:
                status = "recovered (other backend)"
                self.recoveries += 1
            self.last_failure = f"{primary}; {self.fallback}: {self.last_failure}"
        if u is None and p.A_lim is not None:
            u = self._solve_with(self.backend, p.without_joint_limits())
            if u is not None:
                status = "recovered (joint limits relaxed)"
                self.recoveries += 1
                self.relaxed += 1
        if u is None:
            self.failures += 1
            self.consecutive += 1
            self.max_consecutive = max(self.max_consecutive, self.consecutive)
            if not self._warned:
                self._warned = True
                print(
                    f"mptc: QP failed at t = {p.t:.4f} s ({self.backend}: {self.last_failure}); "
                    "holding the previous command, then the safe command (gravity "
                    "compensation with damping); counted in qp_failures",
                    file=sys.stderr,
                )
            if self._last is not None and self.consecutive <= self.max_hold:
                u, status = self._last.copy(), "failed (holding previous command)"
            else:
                u, status = self._safe_command(p), "failed (safe command)"
        else:
            return self._accept(p, u, status)
        return self._solution(p, u, status)

    def _accept(self, p: QPProblem, u: np.ndarray, status: str) -> Solution:
        """A solved tick: reset the failure run, remember u (rung 2 holds it)."""
        self.consecutive = 0
        self._last = u.copy()
        return self._solution(p, u, status)

    def _solution(self, p: QPProblem, u: np.ndarray, status: str) -> Solution:
        act = p.actuation
        n_act = act.n_act
        wrenches, i = [], n_act
        for c in self.contacts:
            wrenches.append(u[i : i + c.dim])
            i += c.dim
        return Solution(act.tau(u), u[:n_act], wrenches, status, 0.0, u, act)

    def _solve_with(self, backend: str, p: QPProblem) -> np.ndarray | None:
        """u from ``backend``, or None (reason in ``last_failure``) when it fails or returns
        a non-finite vector."""
        try:
            u = self._solve_daqp(p) if backend == "daqp" else self._solve_qpsolvers(p, backend)
        except Exception as exc:  # a solver error is a failed tick, handled by the ladder
            self.last_failure = f"{type(exc).__name__}: {exc}"
            return None
        if u is None:
            return None
        # a finite sum proves every entry finite (NaN/inf propagate); otherwise check exactly
        if not math.isfinite(sum(u.tolist())) and not np.isfinite(u).all():
            self.last_failure = "non-finite solution"
            return None
        # the backends meet the torque bounds up to round-off: clip, never beyond a limit
        n = self.model.n_act
        np.clip(u[:n], -self.tau_max, self.tau_max, out=u[:n])
        return u

    def _safe_command(self, p: QPProblem) -> np.ndarray:
        """u of the safe command: tau_j = tau_g,j - d_safe v_j within the limits, w = 0."""
        m = self.model
        u = np.zeros(p.n_u)
        if p.terms is not None:
            nb = m.n_base
            tau_j = p.terms.tau_g[nb:] - self.safe_damping * m.v[nb:]
            u[: m.n_act] = np.clip(tau_j, -self.tau_max, self.tau_max)
        return u

    def _solve_daqp(self, p: QPProblem) -> np.ndarray | None:
        """daqp.solve on [simple bounds; contact rows; equality rows]. With ``warm_start`` it
        starts from the previous active set (``sense`` ACTIVE, and LOWER for a lower bound,
        from the signs of the multipliers), retries cold if that fails."""
        A, up, lo, sense = p.G, p.upper, p.lower, self._sense
        if p.A_lim is not None and p.lo_lim is not None and p.hi_lim is not None:
            A = p.A_lim if A is None else np.vstack((A, p.A_lim))
            up = np.concatenate((up, p.hi_lim))
            lo = np.concatenate((lo, p.lo_lim))
            sense = np.concatenate((sense, np.zeros(p.A_lim.shape[0], dtype=c_int)))
        if p.A_eq is not None and p.b_eq is not None:
            meq = p.A_eq.shape[0]
            A = p.A_eq if A is None else np.vstack((A, p.A_eq))
            up = np.concatenate((up, p.b_eq))
            lo = np.concatenate((lo, np.full(meq, _DAQP_NO_LOWER)))
            sense = np.concatenate(
                (sense, np.full(meq, _DAQP_ACTIVE | _DAQP_IMMUTABLE, dtype=c_int))
            )
        elif A is None:
            A = np.zeros((0, p.n_u))
        # a warm start only for the plain problem (else sense stays all zero: a cold start)
        warm = self.warm_start and p.A_eq is None and p.A_lim is None
        x, _, exitflag, info = self._daqp_solve(p.H, p.g, A, up, lo, sense)
        if not warm:
            if exitflag > 0:
                return x
            self.last_failure = _daqp_reason(exitflag)
            return None
        if exitflag <= 0 and sense.any():
            sense.fill(0)
            x, _, exitflag, info = self._daqp_solve(p.H, p.g, A, up, lo, sense)
        sense.fill(0)
        if exitflag <= 0:
            self.last_failure = _daqp_reason(exitflag)
            return None
        lam = info["lam"]
        sense[lam > 0.0] = _DAQP_ACTIVE
        sense[lam < 0.0] = _DAQP_ACTIVE | _DAQP_LOWER
        return x

    def _solve_qpsolvers(self, p: QPProblem, backend: str) -> np.ndarray | None:
        import qpsolvers  # the proxqp extra (backend_installed)

        G = None if p.G is None else p.G
        h = None if p.G is None else p.h.copy()
        if p.A_lim is not None and p.lo_lim is not None and p.hi_lim is not None:
            rows = [p.A_lim, -p.A_lim] if G is None else [G, p.A_lim, -p.A_lim]
            vals = [p.hi_lim, -p.lo_lim] if h is None else [h, p.hi_lim, -p.lo_lim]
            G, h = np.vstack(rows), np.concatenate(vals)
        n = p.n_u
        # a bounded effort: as the fallback of a failed tick, an unbounded interior-point
        # run took minutes at extreme states (|v| ~ 1e20); the ladder goes on instead
        opts: dict[str, Any] = {"max_iter": PROXQP_MAX_ITER} if backend == "proxqp" else {}
        u = qpsolvers.solve_qp(
            p.H, p.g, G, h, p.A_eq, p.b_eq, p.lower[:n], p.upper[:n], solver=backend, **opts
        )
        if u is None:
            self.last_failure = f"{backend} found no solution"
        return u


def backend_installed(backend: str) -> bool:
    """daqp comes with the core; proxqp (through qpsolvers) with the ``proxqp`` extra."""
    return backend == "daqp" or not missing("proxqp")


#: daqp's exit flags (daqp's documentation)
_DAQP_EXIT = {
    -1: "infeasible",
    -2: "cycling detected",
    -3: "unbounded",
    -4: "iteration limit reached",
    -5: "not convex",
    -6: "initial active set overdetermined",
}


def _daqp_reason(exitflag: int) -> str:
    return f"exitflag {exitflag}: {_DAQP_EXIT.get(exitflag, 'failed')}"
