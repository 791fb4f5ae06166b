"""Solving the tick's :class:`~mptc.formulation.Problem`: the one place that decides between
the closed form and a QP, and the one recovery ladder, for every solver.

:meth:`ProblemSolver.solve_problem`, in order:

0. **closed form** (:func:`mptc.formulation.closed_form`): the unconstrained minimiser, when
   it meets every bound and contact row (``FEASIBILITY_TOL``) and every joint-limit bound
   (``JOINT_LIMIT_TOL``, on the state it leads to): status "ok", no QP. For a fixed
   base this is eq. (36). It is tried on every tick whose problem carries H^-1 already (the
   fixed-base stack: one product), and otherwise (a Cholesky factorisation first) only while
   it can succeed: after a tick whose solution had no bound or row active (within
   ``FEASIBILITY_TOL``) -- a robot resting on active constraints (a torque at its limit, a
   contact at its friction cone) skips it until one tick's QP solution is interior again.
   Either way the command is the problem's optimum; the hint only saves time.
1. **the QP** with the primary backend (``daqp``, default: the dual active-set solver called
   directly; or ``proxqp``: ProxSuite's dense ProxQP called directly with both of its
   iteration counts capped, the ``proxqp`` extra): status "ok", counted in ``limited_ticks``.
   Joint-limit rows enter lazily: only those binding on the last tick at first; when the
   solution leaves the bounds of other joints their rows are added and it is solved again
   (twice at most, then with all rows). An optimum of a problem with fewer rows that meets
   every bound is the full problem's, so this is exact.
2. **without the joint-limit rows** (position / velocity bounds the torque limits cannot
   meet: the common failure, e.g. a joint at its stop moving towards it faster than its
   torque can stop it within one period), with the same backend: "recovered (joint limits
   relaxed)", counted in ``recoveries`` and ``relaxed``;
3. the same problem with the **other backend** (``daqp`` <-> ``proxqp`` when installed, the
   ``proxqp`` extra; with its joint-limit rows, then without): "recovered (other backend)",
   counted in ``recoveries``; proxqp only on a well-scaled problem (entries of H, g below
   ``PROXQP_SCALE_LIMIT`` and the unconstrained minimiser within ``PROXQP_REACH`` times the
   largest bound: at extreme states its bounded iterations still took minutes). It
   comes after rung 2 because an infeasible problem costs proxqp its whole iteration budget
   (~5 ms on Talos) where daqp says "infeasible" at once;
4. the **previous command**, held for at most ``max_hold`` consecutive ticks (default 10):
   "failed (holding previous command)";
5. the **safe command**: gravity compensation with joint damping, tau_j = tau_g,j - d_safe v_j
   (``safe_damping`` [Nms/rad], default 1), within the torque limits, no contact wrench:
   "failed (safe command)". The first tick, with nothing to hold, goes here directly.

``failures`` counts the ticks without a QP solution (rungs 4 and 5), ``max_consecutive`` the
longest run of them; the first failure of a solver prints one line on stderr with the
backend's reason and the time. Every backend run is bounded (daqp's own iteration cap;
``PROXQP_MAX_ITER`` outer and ``PROXQP_MAX_ITER_IN`` inner iterations for proxqp); a backend
that raises or returns non-finite numbers is a failed rung, never a NaN command. Torques are
clipped to the limits after every solve (the backends meet bounds to round-off): a command
never exceeds a limit.
"""

from __future__ import annotations

import inspect
import math
import sys
from collections.abc import Callable
from functools import partial
from typing import Any

import numpy as np

from mptc.errors import ConfigurationError, MissingExtraError
from mptc.extras import missing
from mptc.formulation import FEASIBILITY_TOL, WRENCH_BOUND, Problem, closed_form
from mptc.solvers.limits import JointLimits
from mptc.solvers.solution import Solution

BACKENDS = ("daqp", "proxqp")
#: iteration cap of proxqp (as backend or as the fallback of the recovery ladder)
PROXQP_MAX_ITER = 200
#: lower bound daqp uses for one-sided rows
DAQP_NO_LOWER = -1e30
#: daqp's constraint ``sense`` flags: active (a warm start), at the lower bound, immutable
_DAQP_ACTIVE, _DAQP_LOWER, _DAQP_IMMUTABLE = 1, 2, 4


def backend_installed(backend: str) -> bool:
    """daqp comes with the core; proxqp (ProxSuite, called directly) with the ``proxqp`` extra."""
    return backend == "daqp" or not missing("proxqp")


class ProblemSolver:
    """The solve of a built :class:`~mptc.formulation.Problem` (module docstring); the base of
    :class:`~mptc.solvers.PinvSolver` and :class:`~mptc.solvers.QPSolver`, which build it."""

    contacts: list = []

    def __init__(
        self,
        n_act: int,
        n_base: int,
        tau_max: np.ndarray,
        *,
        backend: str = "daqp",
        warm_start: bool = False,
        max_hold: int = 10,
        safe_damping: float = 1.0,
        joint_limits: JointLimits | None = None,
    ) -> None:
        if backend not in BACKENDS:
            raise ConfigurationError(f"unknown QP backend {backend!r}; use one of {BACKENDS}")
        if not backend_installed(backend):
            raise MissingExtraError("the proxqp QP backend (ProxSuite)", "proxqp")
        if int(max_hold) < 0 or not (np.isfinite(safe_damping) and safe_damping >= 0):
            raise ConfigurationError(
                f"max_hold must be >= 0 ticks and safe_damping >= 0 Nms/rad, got {max_hold}, "
                f"{safe_damping}"
            )
        self._n_act, self._n_base = n_act, n_base
        self.tau_max = tau_max  # the property: checked, kept read-only with its negative
        self.backend = backend
        #: the backend of recovery rung 3 (module docstring), None when not installed
        self.fallback = next((b for b in BACKENDS if b != backend and backend_installed(b)), None)
        self.warm_start = bool(warm_start)  # daqp only: fewer iterations, not less time here
        self.max_hold, self.safe_damping = int(max_hold), float(safe_damping)
        self.joint_limits = joint_limits if joint_limits and joint_limits.n_rows else None
        # joint-limit rows put into the next tick's QP from the start (binding last tick)
        self._limit_rows = np.zeros(self.joint_limits.n_rows if self.joint_limits else 0, bool)
        self.limited_ticks = 0  # ticks solved by a QP (the closed form left a limit)
        self.failures = 0  # ticks without a QP solution
        self.recoveries = 0  # ticks solved by the fallback backend or without joint limits
        self.relaxed = 0  # ticks solved only once the joint-limit rows were dropped
        self.consecutive = self.max_consecutive = 0
        self.last_failure = ""  # the backend's reason of the last failure
        self._warned = False
        self._last: np.ndarray | None = None
        #: whether the closed form may hold on this tick (rung 0: the last solution interior)
        self._interior = True
        self._sense = np.zeros(0, dtype=np.intc)  # daqp's int flags (C int)
        self._daqp_solve = _daqp_solve_function()

    @property
    def tau_max(self) -> np.ndarray:
        """The torque limits [Nm] (n_act, read-only; :data:`~mptc.solvers.limits.NO_LIMIT`
        for none). Assigning new ones re-derives every bound built from them (the torque
        bounds of the next problem and the clip of every solution)."""
        return self._tau_max

    @tau_max.setter
    def tau_max(self, value: np.ndarray) -> None:
        try:
            lim = np.array(value, dtype=float)  # a copy: the caller's array stays theirs
        except (TypeError, ValueError):
            lim = np.full(0, np.nan)  # not numbers: the error below names what was given
        if lim.shape != (self._n_act,) or not (lim > 0).all():
            raise ConfigurationError(
                f"torque limits must be {self._n_act} positive values [Nm] (assign a new "
                f"array to tau_max), got {value!r:.200}"
            )
        neg = -lim
        # read-only: an edit in place would bypass the bounds derived here (assign instead)
        lim.setflags(write=False)
        neg.setflags(write=False)
        self._tau_max, self._tau_min = lim, neg
        self._torque_limits_changed()

    def _torque_limits_changed(self) -> None:
        """Re-derive the bounds a subclass built from :attr:`tau_max` (on every assignment;
        the problem's bound vectors must be writable arrays: daqp refuses read-only ones)."""

    # ------------------------------------------------------------------ joint limits
    def add_joint_limit_rows(self, p: Problem, mask: np.ndarray | None = None) -> None:
        """Set the joint-limit rows of ``p`` (:meth:`JointLimits.rows_on_u`; ``mask``: only
        those rows) at the tick's state."""
        jl, s = self.joint_limits, p.state
        assert jl is not None and s is not None
        act = p.actuation
        U = act if (act.n_base or act.L.shape[0]) else None
        p.A_lim, p.lo_lim, p.hi_lim = jl.rows_on_u(
            s.terms.Minv, s.bias, U, s.q, s.v, mask, p.backend
        )

    def joint_limit_excess(
        self, p: Problem, u: np.ndarray, tau: np.ndarray | None = None
    ) -> np.ndarray:
        """Per joint-limit row, how far the qdd of ``u`` leaves its bounds
        (:meth:`JointLimits.excess`: > 0 beyond); ``tau`` = U u when the caller has it."""
        jl, s = self.joint_limits, p.state
        assert jl is not None and s is not None
        if tau is None:
            tau = p.actuation.tau(u)
        qdd = s.terms.Minv.dot(tau - s.bias)
        return jl.excess(qdd, s.q, s.v, p.backend)

    # ------------------------------------------------------------------ solving
    def solve_problem(self, p: Problem) -> Solution:
        """Rungs 0-5 of the module docstring."""
        jl = self.joint_limits
        u = closed_form(p) if (p.H_inv is not None or self._interior) else None
        if u is not None:
            if jl is None:
                return self._accept(p, u, "ok", qp=False)
            tau = p.actuation.tau(u)  # for the check and the solution
            ex = self.joint_limit_excess(p, u, tau)
            if not _count(ex > JOINT_LIMIT_TOL):
                self._limit_rows = ex > -1e-3  # near a bound: its row starts the next QP
                return self._accept(p, u, "ok", qp=False, tau=tau)
        self.limited_ticks += 1
        if jl is None:
            return self._ladder(p)
        mask = self._limit_rows
        if _count(mask):
            self.add_joint_limit_rows(p, mask)
        for _ in range(2):
            u = self._solve_with(self.backend, p)
            if u is None:
                break
            tau = p.actuation.tau(u)
            ex = self.joint_limit_excess(p, u, tau)
            new = (ex > JOINT_LIMIT_TOL) & ~mask
            if not _count(new):
                # keep the rows at or near (1e-3 rad, rad/s) their bound for the next tick:
                # a joint resting at its stop keeps its row rather than re-adding it
                self._limit_rows = mask & (ex > -1e-3)
                return self._accept(p, u, "ok", tau=tau)
            mask = mask | new
            self.add_joint_limit_rows(p, mask)
        self._limit_rows = np.zeros(jl.n_rows, dtype=bool)
        self.add_joint_limit_rows(p)
        return self._ladder(p)

    def _ladder(self, p: Problem) -> Solution:
        """Rungs 1-5: the primary backend, without joint limits, the other backend, hold, safe."""
        u = self._solve_with(self.backend, p)
        status = "ok"
        if u is None and p.A_lim is not None:
            u = self._solve_with(self.backend, p.without_joint_limits())
            if u is not None:
                status = "recovered (joint limits relaxed)"
                self.recoveries += 1
                self.relaxed += 1
        fb = self.fallback
        if u is None and fb is not None and (fb == "daqp" or _well_scaled(p)):
            primary = self.last_failure
            for q in (p, p.without_joint_limits()) if p.A_lim is not None else (p,):
                u = self._solve_with(fb, q)
                if u is not None:
                    status = "recovered (other backend)"
                    self.recoveries += 1
                    self.relaxed += q is not p
                    break
            self.last_failure = f"{primary}; {fb}: {self.last_failure}"
        if u is not None:
            return self._accept(p, u, status)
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
        return self._solution(p, u, status)

    def _accept(
        self,
        p: Problem,
        u: np.ndarray,
        status: str,
        qp: bool = True,
        tau: np.ndarray | None = None,
    ) -> Solution:
        """A solved tick: reset the failure run, remember u (rung 4 holds it) and whether it
        is interior (rung 0's hint). ``tau``: U u when the joint-limit check computed it."""
        self.consecutive = 0
        self._last = u.copy()
        self._interior = not qp or _interior(p, u)
        return self._solution(p, u, status, tau)

    def _solution(
        self, p: Problem, u: np.ndarray, status: str, tau: np.ndarray | None = None
    ) -> Solution:
        """The tick's :class:`Solution` of ``u`` (``tau`` = U u when known)."""
        act = p.actuation
        n_act = act.n_act
        wrenches, i = [], n_act
        for c in self.contacts:
            wrenches.append(u[i : i + c.dim])
            i += c.dim
        if tau is None:
            tau = act.tau(u)
        return Solution(tau, u[:n_act], wrenches, status, p.regularization, u, act)

    def _solve_with(self, backend: str, p: Problem) -> np.ndarray | None:
        """u from ``backend``, or None (reason in ``last_failure``) when it fails or returns
        a non-finite vector."""
        try:
            if backend == "daqp":
                u = self._solve_daqp(p)
            else:  # "proxqp" (BACKENDS, checked when the solver is made)
                u = self._solve_proxqp(p)
        except Exception as exc:  # a solver error is a failed rung, handled by the ladder
            self.last_failure = f"{type(exc).__name__}: {exc}"
            return None
        if u is None:
            return None
        # a finite sum proves every entry finite (NaN/inf propagate); otherwise check exactly
        if not math.isfinite(sum(u.tolist())) and not np.isfinite(u).all():
            self.last_failure = "non-finite solution"
            return None
        # the backends meet the torque bounds up to round-off: clip, never beyond a limit
        # (np.clip's order, max then min, by the ufuncs: np.clip's wrapper costs ~3 us)
        tau_j = u[: self._n_act]
        np.maximum(tau_j, self._tau_min, out=tau_j)
        np.minimum(tau_j, self._tau_max, out=tau_j)
        return u

    def _safe_command(self, p: Problem) -> np.ndarray:
        """u of the safe command: tau_j = tau_g,j - d_safe v_j within the limits, w = 0."""
        u = np.zeros(p.n_u)
        s = p.state
        if s is not None:
            nb = self._n_base
            tau_j = s.terms.tau_g[nb:] - self.safe_damping * s.v[nb:]
            u[: self._n_act] = np.clip(tau_j, self._tau_min, self._tau_max)
        return u

    def _solve_daqp(self, p: Problem) -> np.ndarray | None:
        """daqp.solve on [simple bounds; contact rows; joint-limit rows; equality rows]. With
        ``warm_start`` (plain problems only) it starts from the previous active set (``sense``
        ACTIVE, and LOWER for a lower bound, from the signs of the multipliers) and retries
        cold if that fails."""
        lower, upper = p.bounds_of_rows()  # [lb; lower], [ub; upper]: the builder's buffers
        A = p.A if p.lower is not None and p.upper is not None else None
        if p.A_lim is not None and p.lo_lim is not None and p.hi_lim is not None:
            A = p.A_lim if A is None else np.vstack((A, p.A_lim))
            lower, upper = np.concatenate((lower, p.lo_lim)), np.concatenate((upper, p.hi_lim))
        meq = 0
        if p.A_eq is not None and p.b_eq is not None:  # equality rows last, no lower bound
            meq = p.A_eq.shape[0]
            A = p.A_eq if A is None else np.vstack((A, p.A_eq))
            upper = np.concatenate((upper, p.b_eq))
            lower = np.concatenate((lower, np.full(meq, DAQP_NO_LOWER)))
        A_all = np.zeros((0, p.n_u)) if A is None else A
        m = upper.shape[0]
        warm = self.warm_start and meq == 0 and p.A_lim is None
        sense = self._sense
        if sense.shape[0] != m:
            sense = self._sense = np.zeros(m, dtype=np.intc)
        elif not warm:
            sense.fill(0)
        if meq:
            sense[m - meq :] = _DAQP_ACTIVE | _DAQP_IMMUTABLE
        x, _, exitflag, info = self._daqp_solve(p.H, p.g, A_all, upper, lower, sense)
        if not warm:
            if exitflag > 0:
                return x
            self.last_failure = _daqp_reason(exitflag)
            return None
        if exitflag <= 0 and sense.any():
            sense.fill(0)
            x, _, exitflag, info = self._daqp_solve(p.H, p.g, A_all, upper, lower, sense)
        sense.fill(0)
        if exitflag <= 0:
            self.last_failure = _daqp_reason(exitflag)
            return None
        lam = info["lam"]
        sense[lam > 0.0] = _DAQP_ACTIVE
        sense[lam < 0.0] = _DAQP_ACTIVE | _DAQP_LOWER
        return x

    def _solve_proxqp(self, p: Problem) -> np.ndarray | None:
        """:func:`_proxqp_bounded` on ``p``; None (reason in ``last_failure``) when it does
        not converge."""
        u = _proxqp_bounded(p)
        if u is None:
            self.last_failure = "proxqp did not converge within its iteration caps"
        return u


def _proxqp_bounded(p: Problem) -> np.ndarray | None:
    """proxsuite's dense ProxQP on ``p`` with both of its iteration counts capped
    (:data:`PROXQP_MAX_ITER` outer, :data:`PROXQP_MAX_ITER_IN` inner: qpsolvers' call caps
    only the outer ones, and with 1,500 inner iterations each a badly scaled tick ran for
    minutes); None when it does not converge."""
    import proxsuite  # the proxqp extra (backend_installed)

    n = p.n_u
    A, lo, up = p.rows()
    C = np.eye(n) if A is None else np.vstack((A, np.eye(n)))
    low = p.lb if lo is None else np.concatenate((np.maximum(lo, -PROXQP_INF), p.lb))
    high = p.ub if up is None else np.concatenate((np.minimum(up, PROXQP_INF), p.ub))
    n_eq = 0 if p.A_eq is None else p.A_eq.shape[0]
    qp = proxsuite.proxqp.dense.QP(n, n_eq, C.shape[0])
    qp.settings.max_iter = PROXQP_MAX_ITER
    qp.settings.max_iter_in = PROXQP_MAX_ITER_IN
    qp.settings.eps_abs = PROXQP_EPS
    qp.init(p.H, p.g, p.A_eq, p.b_eq, C, low, high)
    qp.solve()
    if qp.results.info.status != proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED:
        return None
    return np.array(qp.results.x)


#: proxqp's caps (inner iterations; the outer ones are PROXQP_MAX_ITER), absolute tolerance
#: (qpsolvers' default for it, which the ladder used before) and what stands for "no bound".
#: With these caps a 44-variable Talos tick that does not converge returns in ~0.13 s here
#: (with qpsolvers' call: 406 s); a well-posed one converges in ~1 ms
PROXQP_MAX_ITER_IN = 50
PROXQP_EPS = 1e-3
PROXQP_INF = 1e20

#: [rad or m; rad/s or m/s] the predicted excess over a joint limit (JointLimits.excess) a
#: solution may have and still be accepted without that joint's row: a joint that MuJoCo's
#: soft range limit holds at its stop sits ~1e-8-1e-6 rad beyond it (Talos' grippers), and
#: a closed form that leaves it there is not worth a QP (with 1e-9, the grippers alone sent
#: 860 of talos-stand's 2,001 ticks to the QP); beyond it the row is added
JOINT_LIMIT_TOL = 3e-5

#: proxqp is skipped when the unconstrained minimiser (|g| / |H|) lies beyond this many times
#: the largest finite bound of u (see _well_scaled)
PROXQP_REACH = 1e3

#: beyond this magnitude of H, g or a finite bound, proxqp (rung 3) is skipped (_well_scaled)
PROXQP_SCALE_LIMIT = 1e15


def _well_scaled(p: Problem) -> bool:
    """Whether an iterative backend (proxqp) can be run on ``p`` in bounded time: every entry
    of H and g finite and below :data:`PROXQP_SCALE_LIMIT`, and the unconstrained minimiser's
    scale |g| / |H| within :data:`PROXQP_REACH` times the largest physical bound of u (a
    torque limit; not the wrenches' box :data:`~mptc.formulation.WRENCH_BOUND`). At
    extreme but finite states (|v| >= 1e100) proxqp's iterations, capped in number, took
    48-225 s each; with a base 5.5e8 m from its targets (|H| 1.3, |g| 3.7e11: the minimiser
    at ~1e11 against bounds of 1e6) 406 s (issue 19's fuzz). Such a tick goes on down the
    ladder (hold, safe command) at once: what daqp found infeasible there, an iterative
    solver does not find either."""
    lim = PROXQP_SCALE_LIMIT
    h = float(np.abs(p.H).max(initial=0.0))
    g = float(np.abs(p.g).max(initial=0.0))
    if not (h < lim and g < lim):
        return False
    bounds = np.abs(np.concatenate((p.lb, p.ub)))
    # the limits that mean something: the wrenches' box (WRENCH_BOUND) and daqp's "none"
    # (1e30) are no physical bound (with the box, a quadruped 8e7 m from its targets still
    # ran proxqp's 200 x 50 iterations: 34 ms, 250x the median tick)
    real = bounds[bounds < WRENCH_BOUND]
    reach = PROXQP_REACH * max(float(real.max(initial=1.0)), 1.0)
    return g <= reach * max(h, 1e-300)


def _interior(p: Problem, u: np.ndarray, tol: float = FEASIBILITY_TOL) -> bool:
    """Whether no bound and no contact row of ``p`` is active at ``u`` (within ``tol``): the
    hint that the next tick's closed form may hold (joint-limit rows are not looked at: the
    closed form is checked against the limits themselves, JOINT_LIMIT_TOL, and a joint
    resting at its stop keeps its row active). One check of [u; A u] against its bounds."""
    if p.A_eq is not None:
        return False
    lo, hi = p.bounds_of_rows()
    x = p.with_rows(u)
    # u is finite (a backend's solution, _solve_with): "all strictly inside" is "none active"
    return bool(_count((x > lo + tol) & (x < hi - tol)) == x.shape[0])


_count = np.count_nonzero  # of a bool array, in C (.any() runs a Python wrapper: ~1 us)


#: daqp's exit flags (daqp's documentation)
_DAQP_EXIT = {
    -1: "infeasible",
    -2: "cycling detected",
    -3: "unbounded",
    -4: "iteration limit reached",
    -5: "not convex",
    -6: "initial active set overdetermined",
}


def _daqp_solve_function() -> Callable[..., Any]:
    """``daqp.solve`` with daqp's presolve off where daqp has one (0.11 and newer). Its
    presolve tightens mixed-integer problems only (it returns at once without binary
    constraints, daqp's src/presolve.c), and these QPs have none: the solution is the same
    (bit for bit on 240 Talos ticks), but with it on, each call costs ~25-35 % more here
    (bench/solve_glue.py, ``--only daqp``)."""
    import daqp

    if "presolve" in inspect.signature(daqp.solve).parameters:
        return partial(daqp.solve, presolve=0)
    return daqp.solve


def _daqp_reason(exitflag: int) -> str:
    return f"exitflag {exitflag}: {_DAQP_EXIT.get(exitflag, 'failed')}"


__all__ = ["BACKENDS", "PROXQP_MAX_ITER", "ProblemSolver", "backend_installed"]
