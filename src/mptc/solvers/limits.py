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

import numpy as np
import pinocchio as pin

from mptc.errors import ConfigurationError
from mptc.model import RobotModel

#: what stands for "no limit" in the QP's bound vectors [Nm] / [rad/s^2]
NO_LIMIT = 1e9


def effort_bounds(model: RobotModel, torque_limits: np.ndarray | None = None) -> np.ndarray:
    """tau_max (n_act) [Nm or N]: ``torque_limits`` or the model's effort limits, a zero,
    negative or non-finite limit meaning none (:data:`NO_LIMIT`)."""
    lim = model.effort_limit if torque_limits is None else np.asarray(torque_limits, float)
    if lim.shape != (model.n_act,):
        raise ConfigurationError(
            f"torque limits must have {model.n_act} values [Nm], got shape {lim.shape}"
        )
    return np.where(np.isfinite(lim) & (lim > 0), np.minimum(lim, NO_LIMIT), NO_LIMIT)


def acceleration_bounds(
    q: np.ndarray,
    v: np.ndarray,
    q_min: np.ndarray,
    q_max: np.ndarray,
    v_max: np.ndarray,
    a_max: np.ndarray,
    dt: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) of qdd [rad/s^2 or m/s^2] per joint (module docstring); infinite q_min /
    q_max / v_max mean no such limit."""
    dt2 = dt * dt
    with np.errstate(invalid="ignore", over="ignore"):
        # position, one step ahead
        hi = 2.0 * (q_max - q - dt * v) / dt2
        lo = 2.0 * (q_min - q - dt * v) / dt2
        # viability: dt^2 a^2 + dt (2 v + a_max dt) a + v^2 - 2 a_max (q_max - q - dt v) <= 0
        b = dt * (2.0 * v + a_max * dt)
        c = v * v - 2.0 * a_max * (q_max - q - dt * v)
        disc = b * b - 4.0 * dt2 * c
        root = (-b + np.sqrt(np.maximum(disc, 0.0))) / (2.0 * dt2)
        viab_hi = np.where(disc >= 0.0, np.maximum(-v / dt, root), -v / dt)
        # lower limit: the same with q -> -q
        b = dt * (-2.0 * v + a_max * dt)
        c = v * v - 2.0 * a_max * (q + dt * v - q_min)
        disc = b * b - 4.0 * dt2 * c
        root = (-b + np.sqrt(np.maximum(disc, 0.0))) / (2.0 * dt2)
        viab_lo = -np.where(disc >= 0.0, np.maximum(v / dt, root), v / dt)
    finite_hi, finite_lo = np.isfinite(q_max), np.isfinite(q_min)
    hi = np.where(finite_hi, np.minimum(hi, viab_hi), np.inf)
    lo = np.where(finite_lo, np.maximum(lo, viab_lo), -np.inf)
    # velocity
    vel = np.isfinite(v_max)
    hi = np.where(vel, np.minimum(hi, (v_max - v) / dt), hi)
    lo = np.where(vel, np.maximum(lo, (-v_max - v) / dt), lo)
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
        if not (np.isfinite(dt) and dt > 0):
            raise ConfigurationError(f"joint limits: dt must be > 0 s, got {dt}")
        if not (np.isfinite(margin) and margin >= 0):
            raise ConfigurationError(f"joint limits: margin must be >= 0, got {margin}")
        n = model.n_act
        lo = model.position_lower + margin if position else np.full(n, -np.inf)
        hi = model.position_upper - margin if position else np.full(n, np.inf)
        vmax = model.velocity_limit.copy() if velocity else np.full(n, np.inf)
        # Pinocchio reports "no limit" as +-max float, a URDF's missing limit as 0
        lo = np.where(lo < -1e10, -np.inf, lo)
        hi = np.where(hi > 1e10, np.inf, hi)
        vmax = np.where((vmax > 0) & (vmax < 1e10), vmax, np.inf)
        unbounded = (hi <= lo) | ~np.isfinite(hi - lo)  # both ends needed to be a range
        lo = np.where(unbounded & (hi <= lo), -np.inf, lo)
        hi = np.where(unbounded & (hi <= lo), np.inf, hi)
        has = np.isfinite(lo) | np.isfinite(hi) | np.isfinite(vmax)
        self.model = model
        self.dt = float(dt)
        self.rows = np.flatnonzero(has)
        self.v_idx = self.rows + model.n_base
        self.q_min, self.q_max, self.v_max = lo[self.rows], hi[self.rows], vmax[self.rows]
        if max_acceleration is None:
            M = _mass_matrix(model)
            tau = effort_bounds(model, torque_limits)
            diag = np.diag(M)[model.n_base :]
            amax = 0.5 * tau / np.maximum(diag, 1e-9)
        else:
            amax = np.broadcast_to(np.asarray(max_acceleration, float), (n,)).copy()
            if not (np.isfinite(amax).all() and (amax > 0).all()):
                raise ConfigurationError(
                    f"joint limits: max_acceleration must be > 0 rad/s^2, got {amax.tolist()}"
                )
        self.a_max = np.minimum(amax, NO_LIMIT)[self.rows]
        self._inv_2a = 0.5 / self.a_max
        self._any_pos = bool((np.isfinite(self.q_min) | np.isfinite(self.q_max)).any())

    @property
    def n_rows(self) -> int:
        return int(self.rows.size)

    def bounds(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) of qdd on :attr:`rows` at state (q, v) (module docstring)."""
        x = self.model.joint_positions(q)[self.rows]
        return acceleration_bounds(
            x, v[self.v_idx], self.q_min, self.q_max, self.v_max, self.a_max, self.dt
        )

    def rows_on_u(
        self, Minv: np.ndarray, h: np.ndarray, U: np.ndarray | None, q: np.ndarray, v: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A, lo, hi) with lo <= A u <= hi the bounds on qdd = M^-1 (U u - h), h = C v +
        tau_g; ``U`` None for a fixed base (U = I)."""
        Mr = Minv[self.v_idx]
        A = Mr if U is None else Mr.dot(U)
        b = Mr.dot(h)
        lo, hi = self.bounds(q, v)
        return A, np.maximum(lo, -NO_LIMIT) + b, np.minimum(hi, NO_LIMIT) + b

    def violated(self, qdd: np.ndarray, q: np.ndarray, v: np.ndarray, tol: float = 1e-9) -> bool:
        """Whether ``qdd`` (nv) leaves the bounds at (q, v), checked on the state it leads to
        (cheaper than :meth:`bounds`): (q1, v1) one step ahead inside the position and
        velocity limits and able to stop, |v1| / (2 a_max) v1 short of the limit ahead."""
        dt, r = self.dt, self.v_idx
        vj = v[r]
        v1 = vj + dt * qdd[r]
        if not self._any_pos:
            return bool((np.abs(v1) > self.v_max + tol).any())
        q1 = self.model.joint_positions(q)[self.rows] + 0.5 * dt * (vj + v1)  # x + dt v + ..
        s = v1 * np.abs(v1) * self._inv_2a  # signed stopping distance
        return bool(
            (
                (np.maximum(q1, q1 + s) > self.q_max + tol)
                | (np.minimum(q1, q1 + s) < self.q_min - tol)
                | (np.abs(v1) > self.v_max + tol)
            ).any()
        )


def _mass_matrix(model: RobotModel) -> np.ndarray:
    """M at the reference posture (a Data of its own: the model's per-tick data untouched)."""
    return np.array(pin.crba(model.model, model.model.createData(), model.q_reference))


#: daqp's lower bound of one-sided rows
_DAQP_NO_LOWER = -1e30


def solve_bounded_qp(
    H: np.ndarray,
    g: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    A: np.ndarray | None = None,
    lo: np.ndarray | None = None,
    hi: np.ndarray | None = None,
) -> np.ndarray | None:
    """min 1/2 x^T H x + g^T x s.t. lb <= x <= ub, lo <= A x <= hi by daqp; None on failure."""
    from ctypes import c_int

    import daqp

    if A is None or lo is None or hi is None:
        A = np.zeros((0, H.shape[0]))
        upper, lower = ub, lb
    else:
        upper, lower = np.concatenate((ub, hi)), np.concatenate((lb, lo))
    sense = np.zeros(upper.shape[0], dtype=c_int)
    try:
        x, _, exitflag, _ = daqp.solve(H, g, A, upper, lower, sense)
    except Exception:  # a solver error is a failed solve
        return None
    if exitflag <= 0 or not np.isfinite(x).all():
        return None
    # daqp meets the simple bounds up to round-off: clip, so that a limit is never exceeded
    return np.clip(np.asarray(x, float), lb, ub)
