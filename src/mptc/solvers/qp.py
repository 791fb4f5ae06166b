"""QP over joint torques and contact wrenches, eqs. (48)-(50), for floating-base robots.

    minimise_u   1/2 u^T (T_u^T W T_u + R) u - f_des^T W T_u u          (eq. 50)
    subject to   contact constraints G_c w_c <= h_c(s_c)                 (friction, CoP, f_z bounds)
                 -tau_max <= tau_j <= tau_max                             (joint torque limits)
                 [optional] J_c qdd + Jdot_c v = 0 for fully active contacts (rigid contacts)

with u = [tau_j; w_1; ...; w_nc], tau = U u, U = [S^T, L_1^T, ..., L_nc^T] (eq. 48),
T_u = T U (eq. 24), and the same stacked task rows and weighting W (PWOW by default) as the
pseudo-inverse. R = eps (tr(H)/n_u) I is a small documented regularisation (eps = 1e-9 by
default) that makes the problem strictly convex: it picks the smallest-norm u among
equally good ones (e.g. the internal force between two feet, which no task sees). With no
active inequality and a fully actuated robot the QP returns the pseudo-inverse solution.

Solvers: ``daqp`` (default, dual active set; fastest here) or ``proxqp`` (through
``qpsolvers``). The default backend calls ``daqp.solve`` directly with exactly the arrays
``qpsolvers`` would pass it (the torque limits as simple bounds, then the contact rows, then
any rigid-contact equality rows), which gives the same solution without its per-call overhead.
``warm_start=True`` starts daqp from the previous tick's active set (retried cold if that
fails): it cuts the iterations (walking: median 7 -> 1) but not the time, which daqp's setup
dominates -- measured ~5-15 us *slower* per tick inside the closed loop here, so it is off
by default.
When the solver fails, the previous successful command is held (or zero torques if there is
none), the result's ``status`` says so and the run counts it -- never NaN.

Per tick only what changes is rebuilt: U's S^T block is a cached constant (the L_c^T columns
are the contact frames' LOCAL Jacobians), and the contact rows' matrix G is built once
(again only when a contact's ``constraints`` returns another matrix): only the bounds h(s)
are written each tick.
"""

from __future__ import annotations

import math
from ctypes import c_int
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
import qpsolvers

from mptc import kernel
from mptc.contacts import Contact, PointContact, SurfaceContact
from mptc.errors import ConfigurationError
from mptc.model import DynamicsTerms, RobotModel

if TYPE_CHECKING:
    from mptc.stack import StackedTerms

BACKENDS = ("daqp", "proxqp")

#: lower bound daqp (and qpsolvers' daqp wrapper) uses for one-sided rows
_DAQP_NO_LOWER = -1e30
#: daqp's constraint ``sense`` flags: active (a warm start) and, with it, at the lower bound
_DAQP_ACTIVE, _DAQP_LOWER = 1, 2

_BUILTIN_CONSTRAINTS = (SurfaceContact.constraints, PointContact.constraints)
_LOCAL = pin.ReferenceFrame.LOCAL


@dataclass
class QPSolution:
    """u = [tau_j; wrenches], the generalized force tau = U u, and how the solve went.

    ``U`` (eq. 48) is formed on first access when the solve did not need it.
    """

    u: np.ndarray
    tau: np.ndarray
    tau_j: np.ndarray
    wrenches: list[np.ndarray]
    status: str  # "ok" | "failed (holding previous command)" | "failed (zero torque)"
    _U: np.ndarray | None = field(default=None, repr=False)
    _L: np.ndarray | None = field(default=None, repr=False)  # contact rows L (U = [S^T, L^T])
    _U0: np.ndarray | None = field(default=None, repr=False)

    @property
    def U(self) -> np.ndarray:
        U = self._U
        if U is None:
            assert self._U0 is not None and self._L is not None
            U = self._U = _actuation_from(self._U0, self._L)
        return U


def _actuation_from(U0: np.ndarray, L: np.ndarray) -> np.ndarray:
    """U = [S^T, L^T] (eq. 48) from its constant S^T block (U0) and the contact rows L."""
    U = U0.copy()
    if L.shape[0]:
        U[:, U0.shape[1] - L.shape[0] :] = L.T
    return U


class ContactQP:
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
    ) -> None:
        if backend not in BACKENDS:
            raise ConfigurationError(f"unknown QP backend {backend!r}; use one of {BACKENDS}")
        if backend not in qpsolvers.available_solvers:
            raise ConfigurationError(
                f"QP backend {backend!r} is not installed (pip install {backend})"
            )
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
        weight = model.mass * 9.81
        for c in self.contacts:
            if c.f_ramp is None:
                c.f_ramp = weight
        self.n_u = model.n_act + sum(c.dim for c in contacts)
        big = 1e6
        self.lb = np.concatenate((-lim, np.full(self.n_u - model.n_act, -big)))
        self.ub = -self.lb
        self._last: np.ndarray | None = None
        self.failures = 0
        self._direct_daqp = backend == "daqp"
        self.warm_start = bool(warm_start)  # daqp only (module docstring)
        if self._direct_daqp:
            import daqp

            self._daqp_solve = daqp.solve
        nv, n_act = model.nv, model.n_act
        # U = [S^T, L^T]: the S^T block is constant, the L^T columns change every tick
        self._U0 = np.zeros((nv, self.n_u))
        self._U0[model.n_base :, :n_act] = np.eye(n_act)
        self._L_empty = np.zeros((0, nv))
        self._diag = slice(None, None, self.n_u + 1)  # the diagonal of a C-ordered H.ravel()
        # contact rows G u <= h: G (rebuilt when a contact returns another matrix), and the
        # daqp bound vectors [ub; h] / [lb; -inf] with h filled in place each tick
        self._G: np.ndarray | None = None
        self._G_key: list[np.ndarray] = []
        # no contact rows until the first tick builds them
        self._bupper, self._blower = self.ub.copy(), self.lb.copy()
        self._sense = np.zeros(self.n_u, dtype=c_int)
        self._cinfo: list[tuple] = []  # valid while _cinfo_src equals the contact list
        self._cinfo_src: list[Contact] = []

    def actuation(self, t: float) -> np.ndarray:
        """U = [S^T, L_1^T, ...] (nv x n_u) at the last model update (eq. 48)."""
        return self._actuation()

    def _contact_info(self) -> list[tuple]:
        """Per contact (rebuilt when the contact list changes): (contact, frame id, dim,
        first wrench column, uses Contact.generator, uses a built-in constraints)."""
        info = []
        i = self.model.n_act
        for c in self.contacts:
            info.append(
                (
                    c,
                    c.frame_id,
                    c.dim,
                    i,
                    type(c).generator is Contact.generator,
                    type(c).constraints in _BUILTIN_CONSTRAINTS,
                )
            )
            i += c.dim
        self._cinfo, self._cinfo_src = info, list(self.contacts)
        return info

    def _actuation(self) -> np.ndarray:
        """U = [S^T, L_1^T, ...]: the constant S^T block copied, the L_c^T columns filled."""
        return _actuation_from(self._U0, self._contact_rows_L())

    def _contact_rows_L(self) -> np.ndarray:
        """L = [L_1; L_2; ...] (n_w x nv): the contact generators stacked, tau_ext = L^T w."""
        m = self.model
        info = self._cinfo
        if self._cinfo_src != self.contacts:
            info = self._contact_info()
        if not info:
            return self._L_empty
        pm, pd = m.model, m.data
        rows = []
        for c, fid, k, _, fast_gen, _ in info:
            if fast_gen:
                # Contact.generator's L = [R^T J_lin; R^T J_ang] (J world-aligned) is the
                # frame's LOCAL Jacobian: one Pinocchio call (equal to round-off)
                J = pin.getFrameJacobian(pm, pd, fid, _LOCAL)
                rows.append(J[:3] if k == 3 else J)
            else:
                rows.append(c.generator(m))
        return np.concatenate(rows)

    def _contact_rows(self, t: float) -> tuple[np.ndarray | None, list[Contact]]:
        """G (cached, rebuilt when a contact's constraints() returns another matrix) with the
        current h written into the bound buffers; the fully active contacts (for
        rigid-contact rows)."""
        info = self._cinfo
        if self._cinfo_src != self.contacts:
            info = self._contact_info()
        key = self._G_key
        stale = len(key) != len(info)
        full = []
        rows = []
        for k, (c, _, _, _, _, builtin) in enumerate(info):
            s = c.activation(t)
            if s >= 1.0:
                full.append(c)
            if builtin:  # h = [-s f_min, s f_max, 0, ...]
                Gc = c._G
                lo, hi = c.normal_bounds(s)
                rows.append((Gc, None, -lo, hi))
            else:
                Gc, hc = c.constraints(s)
                rows.append((Gc, hc, 0.0, 0.0))
            if not stale and Gc is not key[k]:
                stale = True
        if stale:
            self._build_rows([p[0] for p in rows])
        bu = self._bupper
        r = self.n_u
        for Gc, hc, lo, hi in rows:
            if hc is None:
                bu[r] = lo
                bu[r + 1] = hi
            else:
                bu[r : r + Gc.shape[0]] = hc
            r += Gc.shape[0]
        return self._G, full

    def _build_rows(self, blocks: list[np.ndarray]) -> None:
        n_ineq = sum(b.shape[0] for b in blocks)
        G = np.zeros((n_ineq, self.n_u))
        r, i = 0, self.model.n_act
        for c, Gc in zip(self.contacts, blocks, strict=True):
            nr = Gc.shape[0]
            G[r : r + nr, i : i + c.dim] = Gc
            r += nr
            i += c.dim
        m = self.n_u + n_ineq
        bu = np.zeros(m)
        bu[: self.n_u] = self.ub
        bl = np.full(m, _DAQP_NO_LOWER)
        bl[: self.n_u] = self.lb
        self._G = G if blocks else None
        self._G_key, self._bupper, self._blower = list(blocks), bu, bl

        self._sense = np.zeros(m, dtype=c_int)

    def solve(
        self, T: np.ndarray, f_des: np.ndarray, W: np.ndarray, terms: DynamicsTerms, t: float
    ) -> QPSolution:
        """Solve eq. (50) for the stacked rows (T, f_des, W) at time t."""
        U = self._actuation()
        cost = kernel.qp_cost
        if cost is not None:  # the same products, compiled (mptc.kernel)
            H, g = cost(T, U, W, f_des, self.eps)
            return self._solve(H, g, U, terms, t, regularised=True)
        Tu = T.dot(U)  # T_u = T U (eq. 24)
        TuW = Tu.T.dot(W)
        # the cost doubled (same minimiser, one product fewer): 2 H = H + H^T, exactly
        # symmetric, and 2 g; the relative regularisation is scale free
        H = TuW.dot(Tu)
        H += H.T
        g = TuW.dot(f_des)
        g *= -2.0
        return self._solve(H, g, U, terms, t)

    def solve_stacked(
        self, st: StackedTerms, terms: DynamicsTerms, t: float, W: np.ndarray | None = None
    ) -> QPSolution:
        """:meth:`solve` for a stack's rows: with the default PWOW weighting and the compiled
        kernel in use, the cost comes from J M^-1 and the Cholesky factor of the task
        inertias (``mptc._kernel.qp_cost_pwow``, no T^T W T); otherwise from (T, f_des, W),
        ``W`` defaulting to the stack's own weighting."""
        cost = kernel.qp_cost_pwow
        Lc = st.ts.Lc
        if cost is None or W is not None or Lc is None or st.layout.mode != "pwow":
            return self.solve(st.T, st.f_des, st.W if W is None else W, terms, t)
        L = self._contact_rows_L()
        m = self.model
        lay = st.layout
        H, g = cost(st.ts.JMinv, Lc, lay.sizes, lay.psi_rows, L, m.n_base, st.f_des, self.eps)
        return self._solve(H, g, None, terms, t, regularised=True, L=L)

    def _solve(
        self,
        H: np.ndarray,
        g: np.ndarray,
        U: np.ndarray | None,
        terms: DynamicsTerms,
        t: float,
        regularised: bool = False,
        L: np.ndarray | None = None,
    ) -> QPSolution:
        """The QP with cost 0.5 u^T H u + g^T u and the constraints; H gets the
        regularisation R here unless it is ``regularised`` already (the kernel adds it).
        The actuation is U, or (when U is None) the contact rows L of U = [S^T, L^T]."""
        m = self.model
        n_act, n_u = m.n_act, self.n_u
        if U is None:
            assert L is not None  # one of the two is given
            if self.rigid_contacts:
                U = _actuation_from(self._U0, L)
        if not regularised:
            H.ravel()[self._diag] += self.eps * max(H.trace() / n_u, 1e-12)
        G, full = self._contact_rows(t)
        A_eq = b_eq = None
        if self.rigid_contacts and full:
            assert U is not None  # formed above whenever rigid contacts are on
            A_eq, b_eq = self._rigid_contact_rows(full, U, terms)
        u = None
        try:
            if self._direct_daqp:
                if A_eq is None and G is not None:
                    u = self._solve_daqp_rows(H, g, G)
                else:
                    u = self._solve_daqp(H, g, G, A_eq, b_eq)
            else:
                h = None if G is None else self._bupper[n_u:].copy()
                u = qpsolvers.solve_qp(
                    H, g, G, h, A_eq, b_eq, self.lb, self.ub, solver=self.backend
                )
        except Exception:  # a solver error is a failed tick, handled below
            u = None
        # a finite sum proves every entry finite (NaN/inf propagate); otherwise check exactly
        if u is None or (not math.isfinite(sum(u.tolist())) and not np.isfinite(u).all()):
            self.failures += 1
            if self._last is not None:
                u, status = self._last.copy(), "failed (holding previous command)"
            else:
                u, status = np.zeros(n_u), "failed (zero torque)"
        else:
            status = "ok"
            self._last = u.copy()
        wrenches = [u[i : i + k] for _, _, k, i, _, _ in self._cinfo]
        tau_j = u[:n_act]
        if U is not None:
            tau = U.dot(u)
        else:  # tau = S^T tau_j + L^T w (eq. 48) without forming U
            assert L is not None
            tau = L.T.dot(u[n_act:]) if L.shape[0] else np.zeros(m.nv)
            tau[m.n_base :] += tau_j
        return QPSolution(u, tau, tau_j, wrenches, status, U, L, self._U0)

    def _solve_daqp_rows(self, H: np.ndarray, g: np.ndarray, G: np.ndarray) -> np.ndarray | None:
        """daqp.solve on the cached bounds and contact rows. With ``warm_start`` it starts
        from the previous tick's active set (``sense`` flags ACTIVE, and LOWER for a lower
        bound, from the signs of the multipliers), retries cold if that fails, and keeps the
        new active set for the next tick."""
        sense = self._sense
        x, _, exitflag, info = self._daqp_solve(H, g, G, self._bupper, self._blower, sense)
        if not self.warm_start:
            return x if exitflag > 0 else None
        if exitflag <= 0 and sense.any():
            sense.fill(0)
            x, _, exitflag, info = self._daqp_solve(H, g, G, self._bupper, self._blower, sense)
        sense.fill(0)
        if exitflag <= 0:
            return None
        lam = info["lam"]
        sense[lam > 0.0] = _DAQP_ACTIVE
        sense[lam < 0.0] = _DAQP_ACTIVE | _DAQP_LOWER
        return x

    def _solve_daqp(
        self,
        H: np.ndarray,
        g: np.ndarray,
        G: np.ndarray | None,
        A_eq: np.ndarray | None,
        b_eq: np.ndarray | None,
    ) -> np.ndarray | None:
        """daqp.solve on the arrays qpsolvers' daqp wrapper builds: simple bounds first."""
        bu, bl, sense = self._bupper, self._blower, self._sense
        A = G
        if A_eq is not None and b_eq is not None:
            meq = A_eq.shape[0]
            A = A_eq if G is None else np.vstack((G, A_eq))
            bu = np.concatenate((bu, b_eq))
            bl = np.concatenate((bl, np.full(meq, _DAQP_NO_LOWER)))
            sense = np.concatenate((sense, np.full(meq, 5, dtype=c_int)))
        elif A is None:
            A = np.zeros((0, self.n_u))
        x, _, exitflag, _ = self._daqp_solve(H, g, A, bu, bl, sense)
        return x if exitflag > 0 else None

    def _rigid_contact_rows(
        self, contacts: list[Contact], U: np.ndarray, terms: DynamicsTerms
    ) -> tuple[np.ndarray, np.ndarray]:
        """J_c M^-1 U u = J_c M^-1 (C v + tau_g) - Jdot_c v: the contacts do not accelerate."""
        m = self.model
        rows_A, rows_b = [], []
        h = terms.C.dot(m.v) + terms.tau_g
        for c in contacts:
            ft = m.frame(c.frame_id)
            J = ft.J[: c.dim] if c.dim == 3 else ft.J
            Jd = ft.Jdot[: c.dim] if c.dim == 3 else ft.Jdot
            JMinv = J.dot(terms.Minv)
            rows_A.append(JMinv.dot(U))
            rows_b.append(JMinv.dot(h) - Jd.dot(m.v))
        return np.vstack(rows_A), np.concatenate(rows_b)
