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

Solvers (through ``qpsolvers``): ``daqp`` (default, dual active set; fastest here) or
``proxqp``. When the solver fails, the previous successful command is held (or zero torques
if there is none), the result's ``status`` says so and the run counts it -- never NaN.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import qpsolvers

from mptc.contacts import Contact
from mptc.errors import ConfigurationError
from mptc.model import DynamicsTerms, RobotModel

BACKENDS = ("daqp", "proxqp")


@dataclass
class QPSolution:
    """u = [tau_j; wrenches], the generalized force tau = U u, and how the solve went."""

    u: np.ndarray
    tau: np.ndarray
    tau_j: np.ndarray
    wrenches: list[np.ndarray]
    status: str  # "ok" | "failed (holding previous command)" | "failed (zero torque)"
    U: np.ndarray


class ContactQP:
    """The QP of eq. (50) for a model with a floating base (or a fixed one, U = I)."""

    def __init__(self, model: RobotModel, contacts: list[Contact], *, backend: str = "daqp",
                 torque_limits: np.ndarray | None = None, rigid_contacts: bool = False,
                 eps: float = 1e-9) -> None:
        if backend not in BACKENDS:
            raise ConfigurationError(f"unknown QP backend {backend!r}; use one of {BACKENDS}")
        if backend not in qpsolvers.available_solvers:
            raise ConfigurationError(f"QP backend {backend!r} is not installed (pip install {backend})")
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
                f"torque limits must be {model.n_act} positive values [Nm], got {lim.tolist()}")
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

    def actuation(self, t: float) -> np.ndarray:
        """U = [S^T, L_1^T, ...] (nv x n_u) at the last model update (eq. 48)."""
        m = self.model
        U = np.zeros((m.nv, self.n_u))
        U[m.n_base:, : m.n_act] = np.eye(m.n_act)
        i = m.n_act
        for c in self.contacts:
            U[:, i : i + c.dim] = c.generator(m).T
            i += c.dim
        return U

    def solve(self, T: np.ndarray, f_des: np.ndarray, W: np.ndarray, terms: DynamicsTerms,
              t: float) -> QPSolution:
        """Solve eq. (50) for the stacked rows (T, f_des, W) at time t."""
        m = self.model
        U = self.actuation(t)
        Tu = T.dot(U)
        TuW = Tu.T.dot(W)
        H = TuW.dot(Tu)
        H = 0.5 * (H + H.T)
        H[np.diag_indices_from(H)] += self.eps * max(H.trace() / self.n_u, 1e-12)
        g = -TuW.dot(f_des)
        Gs, hs = [], []
        i = m.n_act
        A_eq = b_eq = None
        rigid_rows = []
        for c in self.contacts:
            s = c.activation(t)
            Gc, hc = c.constraints(s)
            G = np.zeros((Gc.shape[0], self.n_u))
            G[:, i : i + c.dim] = Gc
            Gs.append(G)
            hs.append(hc)
            i += c.dim
            if self.rigid_contacts and s >= 1.0:
                rigid_rows.append(c)
        if rigid_rows:
            A_eq, b_eq = self._rigid_contact_rows(rigid_rows, U, terms)
        G = np.vstack(Gs) if Gs else None
        h = np.concatenate(hs) if hs else None
        u = None
        try:
            u = qpsolvers.solve_qp(H, g, G, h, A_eq, b_eq, self.lb, self.ub, solver=self.backend)
        except Exception:  # a solver error is a failed tick, handled below
            u = None
        if u is None or not np.isfinite(u).all():
            self.failures += 1
            if self._last is not None:
                u, status = self._last.copy(), "failed (holding previous command)"
            else:
                u, status = np.zeros(self.n_u), "failed (zero torque)"
        else:
            status = "ok"
            self._last = u.copy()
        wrenches = []
        i = m.n_act
        for c in self.contacts:
            wrenches.append(u[i : i + c.dim])
            i += c.dim
        return QPSolution(u=u, tau=U.dot(u), tau_j=u[: m.n_act], wrenches=wrenches, status=status, U=U)

    def _rigid_contact_rows(self, contacts: list[Contact], U: np.ndarray,
                            terms: DynamicsTerms) -> tuple[np.ndarray, np.ndarray]:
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
