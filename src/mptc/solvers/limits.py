"""Actuator and joint limits as constraints on u (issue 11): effort limits and the
viability-based acceleration bounds that keep joints inside their position and velocity
limits (A. Del Prete, "Joint position and velocity bounds in discrete-time acceleration /
torque control of robot manipulators", IEEE RA-L 3(1), 2018).

Acceleration is affine in u: qdd = M^-1 (U u - C v - tau_g) (eqs. 1, 48), so bounds
lo <= qdd_j <= hi on the limited joints are the rows lo + b <= A u <= hi + b with
A = (M^-1 U)[rows], b = (M^-1 (C v + tau_g))[rows].

Bounds of one joint with position q in [q_min, q_max], velocity |v| <= v_max, a horizon
dt (the control period) and the deceleration a_max the joint can be assumed to have
(:func:`acceleration_bounds`):

* position, one step ahead: q + dt v + dt^2/2 qdd <= q_max, i.e. qdd <= 2 (q_max - q - dt v)/dt^2;
* viability: the state after the step (q1, v1) = (q + dt v + dt^2/2 qdd, v + dt qdd) must be
  able to stop before the limit with deceleration a_max, v1^2 <= 2 a_max (q_max - q1) when
  v1 >= 0: a quadratic inequality in qdd whose larger root is the bound (any qdd <= -v/dt,
  which makes v1 <= 0, is viable);
* velocity: |v + dt qdd| <= v_max;

and the mirror images for the lower limits. A state already outside its limits gets the
bounds that bring it back (they stay consistent: lo <= hi always).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from mptc.errors import ConfigurationError
from mptc.model import RobotModel
from mptc.reals import LIMIT_MARGIN, MAX_ACCELERATION, TIME_STEP
from mptc.solvers.actuation import Actuation

if TYPE_CHECKING:
    from mptc.backends import Backend

#: what stands for "no limit" in the QP's bound vectors [Nm] / [rad/s^2]
NO_LIMIT = 1e9
#: a position [rad, m] / velocity [rad/s, m/s] limit that stands for none
FAR = 1e9


def effort_bounds(model: RobotModel, torque_limits: np.ndarray | None = None) -> np.ndarray:
    """tau_max (n_act) [Nm or N]: ``torque_limits`` or the model's effort limits, a zero,
    negative or non-finite limit meaning none (:data:`NO_LIMIT`)."""
    lim = model.effort_limit if torque_limits is None else np.asarray(torque_limits, float)
    if lim.shape != (model.n_act,):
        raise ConfigurationError(
            f"torque limits must have {model.n_act} values [Nm], got shape {lim.shape}"
        )
    return np.where(np.isfinite(lim) & (lim > 0), np.minimum(lim, NO_LIMIT), NO_LIMIT)


def upper_acceleration_bound(
    q: np.ndarray, v: np.ndarray, q_max: np.ndarray, v_max: np.ndarray, a_max: np.ndarray, dt: float
) -> np.ndarray:
    """hi of qdd [rad/s^2 or m/s^2] per joint from the upper limits (module docstring); the
    lower bound is ``-upper_acceleration_bound(-q, -v, -q_min, v_max, a_max, dt)``. Limits
    must be finite (a joint without one has a far one, :data:`FAR`)."""
    dt2 = dt * dt
    room = q_max - q - dt * v  # what is left to the limit after one step at qdd = 0
    # viability: dt^2 a^2 + dt (2 v + a_max dt) a + v^2 - 2 a_max room <= 0, larger root;
    # no real root (disc < 0): only a <= -v/dt (v1 <= 0) is viable, which max() gives since
    # the root of the clipped disc is -v/dt - a_max/2
    b = dt * (2.0 * v + a_max * dt)
    disc = b * b - 4.0 * dt2 * (v * v - 2.0 * a_max * room)
    viab = np.maximum(-v / dt, (np.sqrt(np.maximum(disc, 0.0)) - b) / (2.0 * dt2))
    # with the one-step position bound and the velocity bound
    return np.minimum(np.minimum(2.0 * room / dt2, viab), (v_max - v) / dt)


def acceleration_bounds(
    q: np.ndarray,
    v: np.ndarray,
    q_min: np.ndarray,
    q_max: np.ndarray,
    v_max: np.ndarray,
    a_max: np.ndarray,
    dt: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) of qdd [rad/s^2 or m/s^2] per joint (module docstring), both sides in one
    pass (the lower limit is the upper one with q -> -q); finite limits (:data:`FAR`)."""
    n = q.shape[0]
    both = upper_acceleration_bound(
        np.concatenate((q, -q)),
        np.concatenate((v, -v)),
        np.concatenate((q_max, -q_min)),
        np.concatenate((v_max, v_max)),
        np.concatenate((a_max, a_max)),
        dt,
    )
    hi, lo = both[:n], -both[n:]
    # outside the limits (or both bounds binding at once): keep lo <= hi, towards the inside
    bad = lo > hi
    if bad.any():
        mid = 0.5 * (lo + hi)
        lo, hi = np.where(bad, mid, lo), np.where(bad, mid, hi)
    return lo, hi


class JointLimits:
    """Position and velocity limits of a model's actuated joints as acceleration bounds.

    ``dt`` [s] the horizon (the control period); ``max_acceleration`` [rad/s^2] the
    deceleration the viability bound may count on: a number, one per actuated joint, or None
    for half of what the effort limit gives the joint alone at the reference posture,
    0.5 tau_max,j / M_jj(q_ref) (a conservative estimate: gravity and the other joints take
    part of the torque). ``margin`` [rad or m] shrinks the position limits. Only joints with
    a finite position or velocity limit get rows (:attr:`rows`, indices into the actuated
    joints).
    """

    def __init__(
        self,
        model: RobotModel,
        dt: float,
        max_acceleration: float | np.ndarray | None = None,
        *,
        position: bool = True,
        velocity: bool = True,
        margin: float = 0.0,
        torque_limits: np.ndarray | None = None,
    ) -> None:
        dt = TIME_STEP.check(dt, "joint limits: dt")
        margin = LIMIT_MARGIN.check(margin, "joint limits: margin")
        n = model.n_act
        lo = model.position_lower + margin if position else np.full(n, -np.inf)
        hi = model.position_upper - margin if position else np.full(n, np.inf)
        vmax = model.velocity_limit.copy() if velocity else np.full(n, np.inf)
        # Pinocchio reports "no limit" as +-max float, a URDF's missing limit as 0
        lo = np.where(lo < -1e10, -np.inf, lo)
        hi = np.where(hi > 1e10, np.inf, hi)
        vmax = np.where((vmax > 0) & (vmax < 1e10), vmax, np.inf)
        empty = hi <= lo  # no range given (a URDF joint with lower = upper = 0): no limit
        lo, hi = np.where(empty, -np.inf, lo), np.where(empty, np.inf, hi)
        has = np.isfinite(lo) | np.isfinite(hi) | np.isfinite(vmax)
        self.model = model
        self.dt = float(dt)
        self.rows = np.flatnonzero(has)
        self.v_idx = self.rows + model.n_base
        self._any_pos = bool((np.isfinite(lo) | np.isfinite(hi))[self.rows].any())
        # finite stand-ins for "none": the bounds then need no special cases
        fin = np.nan_to_num
        self.q_min = fin(lo[self.rows], neginf=-FAR)
        self.q_max = fin(hi[self.rows], posinf=FAR)
        self.v_max = fin(vmax[self.rows], posinf=FAR)
        if max_acceleration is None:
            M = _mass_matrix(model)
            tau = effort_bounds(model, torque_limits)
            diag = np.diag(M)[model.n_base :]
            amax = 0.5 * tau / np.maximum(diag, 1e-9)
        else:
            amax = MAX_ACCELERATION.check_all(max_acceleration, "joint limits: max_acceleration")
            amax = np.broadcast_to(amax, (n,)).copy()
        self.a_max = np.minimum(amax, NO_LIMIT)[self.rows]
        self._inv_2a = 0.5 / self.a_max

    @property
    def n_rows(self) -> int:
        return int(self.rows.size)

    def bounds(
        self,
        q: np.ndarray,
        v: np.ndarray,
        mask: np.ndarray | None = None,
        backend: Backend | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) of qdd on :attr:`rows` (``mask``: on those of them) at state (q, v);
        computed by ``backend`` when it has a compiled form (:func:`acceleration_bounds`
        otherwise)."""
        x = self.model.joint_positions(q)[self.rows]
        vj = v[self.v_idx]
        qmin, qmax, vmax, amax = self.q_min, self.q_max, self.v_max, self.a_max
        if mask is not None:
            x, vj, qmin, qmax, vmax, amax = (
                x[mask],
                vj[mask],
                qmin[mask],
                qmax[mask],
                vmax[mask],
                amax[mask],
            )
        if backend is not None:
            out = backend.joint_acceleration_bounds(x, vj, qmin, qmax, vmax, amax, self.dt)
            if out is not None:
                return out
        return acceleration_bounds(x, vj, qmin, qmax, vmax, amax, self.dt)

    def rows_on_u(
        self,
        Minv: np.ndarray,
        h: np.ndarray,
        U: np.ndarray | Actuation | None,
        q: np.ndarray,
        v: np.ndarray,
        mask: np.ndarray | None = None,
        backend: Backend | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A, lo, hi) with lo <= A u <= hi the bounds on qdd = M^-1 (U u - h), h = C v +
        tau_g; ``U`` None for a fixed base (U = I), the matrix or the
        :class:`~mptc.solvers.actuation.Actuation` (then U is not formed); ``mask``
        (n_rows bools) keeps only some of the rows."""
        lo, hi = self.bounds(q, v, mask, backend)
        r = self.v_idx if mask is None else self.v_idx[mask]
        Mr = Minv[r]
        if U is None:
            A = Mr
        elif isinstance(U, Actuation):
            A = U.times(Mr)
        else:
            A = Mr.dot(U)
        b = Mr.dot(h)
        return A, np.maximum(lo, -NO_LIMIT) + b, np.minimum(hi, NO_LIMIT) + b

    def excess(
        self, qdd: np.ndarray, q: np.ndarray, v: np.ndarray, backend: Backend | None = None
    ) -> np.ndarray:
        """Per row, how far ``qdd`` (nv) leaves the bounds at (q, v) (> 0: beyond; < 0: the
        margin), checked on the state it leads to (cheaper than :meth:`bounds`): (q1, v1)
        one step ahead inside the position [rad, m] and velocity [rad/s, m/s] limits and able
        to stop, |v1| v1 / (2 a_max) short of the limit ahead. The largest of the three.
        Computed by ``backend`` when it has a compiled form."""
        dt, r = self.dt, self.v_idx
        vj = v[r]
        if backend is not None:
            out = backend.joint_limit_excess(
                qdd[r], self.model.joint_positions(q)[self.rows], vj, self.q_min, self.q_max,
                self.v_max, self._inv_2a, dt, self._any_pos,
            )  # fmt: skip
            if out is not None:
                return out
        v1 = vj + dt * qdd[r]
        ev = np.abs(v1) - self.v_max
        if not self._any_pos:
            return ev
        q1 = self.model.joint_positions(q)[self.rows] + 0.5 * dt * (vj + v1)  # x + dt v + ..
        s = q1 + v1 * np.abs(v1) * self._inv_2a  # where it stops at a_max
        return np.maximum(
            np.maximum(np.maximum(q1, s) - self.q_max, self.q_min - np.minimum(q1, s)), ev
        )

    def violations(
        self, qdd: np.ndarray, q: np.ndarray, v: np.ndarray, tol: float = 1e-9
    ) -> np.ndarray:
        """Per row, whether ``qdd`` (nv) leaves the bounds at (q, v) by more than ``tol``."""
        return self.excess(qdd, q, v) > tol

    def violated(self, qdd: np.ndarray, q: np.ndarray, v: np.ndarray, tol: float = 1e-9) -> bool:
        """Whether ``qdd`` (nv) leaves the bounds at (q, v) (:meth:`violations`)."""
        return bool((self.excess(qdd, q, v) > tol).any())


def _mass_matrix(model: RobotModel) -> np.ndarray:
    """M at the reference posture (a Data of its own: the model's per-tick data untouched)."""
    return np.array(pin.crba(model.model, model.model.createData(), model.q_reference))
