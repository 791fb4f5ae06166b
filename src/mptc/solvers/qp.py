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

:meth:`QPSolver.build` builds the tick's :class:`~mptc.formulation.Problem` from the stack's
rows and the contacts (each contact gives its generator L and constraints G, h);
:meth:`~mptc.solvers.ladder.ProblemSolver.solve_problem` solves it: the closed form when no
bound or row binds (then no QP runs), else daqp (default; dual active set, called directly)
or proxqp, with the recovery ladder of :mod:`mptc.solvers.ladder` (other backend, joint
limits relaxed, hold the previous command, the safe command). Nothing here solves.

With ``joint_limits`` (a :class:`~mptc.solvers.limits.JointLimits`) the acceleration bounds
that keep the joints inside their position and velocity limits are rows of the problem
(after the contact rows), added only when the solution without them leaves the bounds.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from mptc.contacts import Contact
from mptc.errors import ConfigurationError
from mptc.formulation import WRENCH_BOUND, Problem, TickState, regularise
from mptc.model import DynamicsTerms, RobotModel
from mptc.solvers.actuation import Actuation
from mptc.solvers.ladder import BACKENDS, DAQP_NO_LOWER, PROXQP_MAX_ITER, ProblemSolver
from mptc.solvers.ladder import backend_installed as backend_installed
from mptc.solvers.limits import JointLimits
from mptc.solvers.solution import Solution

if TYPE_CHECKING:
    from mptc.stack import StackedTerms

#: bound on the wrench entries of u (they are limited by the contact rows)
_BIG = WRENCH_BOUND

#: the problem type of 0.2 (an alias: the formulation's one object)
QPProblem = Problem


class QPSolver(ProblemSolver):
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
        names = [c.name for c in contacts]
        if len(set(names)) != len(names):
            raise ConfigurationError(f"contact names must be unique, got {names}")
        lim = model.effort_limit if torque_limits is None else np.asarray(torque_limits, float)
        if lim.shape != (model.n_act,) or (lim <= 0).any():
            raise ConfigurationError(
                f"torque limits must be {model.n_act} positive values [Nm], got {lim.tolist()}"
            )
        self.n_u = model.n_act + sum(c.dim for c in contacts)
        # the bounds of u and of the contact rows G u <= h, kept for every tick in two
        # buffers [lb of u; lower of the rows], [ub of u; h] (the problem's ``stacked``):
        # torque part from tau_max (_torque_limits_changed, called by the base class below),
        # wrench part and h written in place by _fill_rows; G rebuilt only when a contact
        # returns another matrix (_build_rows, which makes new buffers)
        self._buffers(0)
        super().__init__(
            model.n_act, model.n_base, lim, backend=backend, warm_start=warm_start,
            max_hold=max_hold, safe_damping=safe_damping, joint_limits=joint_limits,
        )  # fmt: skip
        self.model = model
        self.contacts = list(contacts)
        self.rigid_contacts = rigid_contacts
        self.eps = float(eps)
        self._G: np.ndarray | None = None
        self._G_key: list[np.ndarray] = []
        self._released: list[bool] = []  # per contact: its wrench fixed to 0 by the bounds
        self._L_empty = np.zeros((0, model.nv))

    def _buffers(self, n_ineq: int) -> None:
        """New bound buffers for ``n_ineq`` contact rows: u within [-_BIG, _BIG] (the torque
        part is then written from tau_max), rows G u <= 0 without a lower bound."""
        n_u = self.n_u
        self._lo = np.full(n_u + n_ineq, DAQP_NO_LOWER)
        self._hi = np.zeros(n_u + n_ineq)
        self._lo[:n_u], self._hi[:n_u] = -_BIG, _BIG
        self._u_lb, self._h_lower = self._lo[:n_u], self._lo[n_u:]
        self._u_ub, self._h = self._hi[:n_u], self._hi[n_u:]

    def _torque_limits_changed(self) -> None:
        """lb, ub of u (torques at -+tau_max, wrenches at -+_BIG) and the torque part of the
        per-tick bounds, written in place (a released contact's zero bounds stay)."""
        n = self._n_act
        self.lb = np.concatenate((self._tau_min, np.full(self.n_u - n, -_BIG)))
        self.ub = -self.lb
        self._u_lb[:n] = self._tau_min
        self._u_ub[:n] = self._tau_max

    # ------------------------------------------------------------------ building
    def actuation(self) -> Actuation:
        """U = [S^T, L_1^T, ...] (eq. 48) at the last model update, from the contacts' L."""
        m = self.model
        cs = self.contacts
        L = np.concatenate([c.generator(m) for c in cs]) if cs else self._L_empty
        return Actuation(m.n_base, m.n_act, L)

    def build(self, st: StackedTerms, terms: DynamicsTerms, t: float) -> Problem:
        """The problem of eq. (50) at time t for the stack's rows ``st``: the stack's cost
        (:meth:`~mptc.weighting.Weighting.qp_cost`), regularised by
        :func:`~mptc.formulation.regularise` (R = eps tr(H)/n_u I), the torque bounds, the
        contact rows and, with ``rigid_contacts``, the rigid-contact equality rows."""
        act = self.actuation()
        H, g = st.layout.weighting.qp_cost(st, act, 0.0)
        reg = regularise(H, g, None, eps_floor=self.eps)
        G, active = self._contact_rows(t)
        state = st.state  # the tick's snapshot (StackedTerms makes it)
        A_eq = b_eq = None
        if self.rigid_contacts and active:
            A_eq, b_eq = self._rigid_contact_rows(active, act.U, state)
        return Problem(
            reg.H, reg.g, self._u_lb, self._u_ub, act, state, G,
            None if G is None else self._h_lower, None if G is None else self._h,
            A_eq, b_eq, 0.0, backend=st.backend,
            stacked=None if G is None else (self._lo, self._hi),
        )  # fmt: skip

    def _contact_rows(self, t: float) -> tuple[np.ndarray | None, list[Contact]]:
        """G (rebuilt when a contact's constraints come with another matrix) with the current
        h written in place; the fully active contacts.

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
        key, h, lo, up, was = self._G_key, self._h, self._u_lb, self._u_ub, self._released
        if check and len(key) != len(self.contacts):
            return None
        r, i = 0, self.model.n_act
        for k, c in enumerate(self.contacts):
            s = c.activation(t)
            if s >= 1.0:
                full.append(c)
            Gc, hc = c.constraints(s)
            if check and Gc is not key[k]:
                return None
            n = hc.shape[0]
            rel = s <= 0.0
            h[r : r + n] = _BIG if rel else hc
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
        self._buffers(n_ineq)
        self._u_lb[:], self._u_ub[:] = self.lb, self.ub
        self._G = G if blocks else None
        self._G_key = list(blocks)
        self._released = [False] * len(blocks)  # the new bound vectors: no wrench fixed

    def _rigid_contact_rows(
        self, contacts: list[Contact], U: np.ndarray, state: TickState
    ) -> tuple[np.ndarray, np.ndarray]:
        """J_c M^-1 U u = J_c M^-1 (C v + tau_g) - Jdot_c v: the contacts do not accelerate."""
        m = self.model
        rows_A, rows_b = [], []
        h = state.bias
        for c in contacts:
            ft = m.frame(c.frame_id)
            J, Jd = ft.J[: c.dim], ft.Jdot[: c.dim]
            JMinv = J.dot(state.terms.Minv)
            rows_A.append(JMinv.dot(U))
            rows_b.append(JMinv.dot(h) - Jd.dot(state.v))
        return np.vstack(rows_A), np.concatenate(rows_b)

    # ------------------------------------------------------------------ solving
    def solve(self, st: StackedTerms, terms: DynamicsTerms, t: float) -> Solution:
        """Build eq. (50) at time t and solve it (:mod:`mptc.solvers.ladder`)."""
        return self.solve_problem(self.build(st, terms, t))


__all__ = ["BACKENDS", "PROXQP_MAX_ITER", "QPProblem", "QPSolver", "backend_installed"]
