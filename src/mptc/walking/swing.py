"""Swing-foot trajectories between two footholds.

With ``s = (t - t0) / T`` in [0, 1] and the minimum-jerk blend
``sigma(s) = 10 s^3 - 15 s^4 + 6 s^5`` (Flash & Hogan, "The coordination of arm movements",
J. Neurosci. 5(7), 1985: the rest-to-rest quintic minimising integrated squared jerk):

* x, y:  ``p_xy(s) = p0_xy + (p1_xy - p0_xy) sigma(s)``;
* z:     ``z(s) = z0 + (z1 - z0) sigma(s) + s^3 (1 - s)^3 (a + b s)``, a 7th-order polynomial
  with zero velocity and acceleration at both ends, ``z(1/2) = max(z0, z1) + apex_height``
  and ``z'(1/2) = 0`` (the apex is a stationary point at mid-swing). For ``z0 = z1`` it is
  ``z0 + 64 h s^3 (1 - s)^3``;
* yaw:   ``psi(s) = psi0 + wrap(psi1 - psi0) sigma(s)`` (the short way round), the sole
  rotating about the world z axis only: ``R = Rz(psi)``, ``omega = [0, 0, psi_dot]`` and
  ``omega_dot = [0, 0, psi_ddot]`` in the world frame, exactly.

Position and yaw are C-infinity inside the swing, and position, velocity and acceleration
are continuous at lift-off and touch-down (zero velocity and acceleration there), so the
trajectory is C2 when joined with a foot at rest. Outside [t0, t0 + T] the foot rests at
the corresponding end pose.
"""

from __future__ import annotations

import numpy as np
from numpy.polynomial import polynomial as P

from mptc.walking.footsteps import (
    Footstep,
    _check_positive,
    _check_real,
    _fail,
    rot_z,
    wrap_angle,
)
from mptc.walking.poly import PolyTriple

#: Coefficients of the minimum-jerk blend sigma(s) = 10 s^3 - 15 s^4 + 6 s^5 (ascending powers).
MIN_JERK = np.array([0.0, 0.0, 0.0, 10.0, -15.0, 6.0])
#: Coefficients of g(s) = s^3 (1 - s)^3 (ascending powers).
_BUMP = np.array([0.0, 0.0, 0.0, 1.0, -3.0, 3.0, -1.0])


def _vec3(ctx: str, name: str, value: object) -> np.ndarray:
    try:
        v = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise _fail(ctx, name, value, "a finite 3-vector [m]") from None
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise _fail(ctx, name, value, "a finite 3-vector [m]")
    return v


class SwingTrajectory:
    """Swing-foot position and yaw from ``(p0, yaw0)`` at ``t0`` to ``(p1, yaw1)`` at ``t0 + T``.

    Args:
        p0: lift-off position of the sole frame in the world, (3,) [m].
        yaw0: lift-off yaw about world z [rad].
        p1: touch-down position, (3,) [m].
        yaw1: touch-down yaw [rad] (reached the short way round from ``yaw0``).
        t0: lift-off time [s].
        duration: swing duration T [s], > 0.
        apex_height: clearance at mid-swing above ``max(p0_z, p1_z)`` [m], >= 0.

    Raises:
        ConfigurationError: a non-finite input, ``duration <= 0`` or ``apex_height < 0``.
    """

    def __init__(
        self,
        p0: np.ndarray,
        yaw0: float,
        p1: np.ndarray,
        yaw1: float,
        t0: float,
        duration: float,
        apex_height: float = 0.05,
    ) -> None:
        ctx = "SwingTrajectory"
        self.p0 = _vec3(ctx, "p0", p0)
        self.p1 = _vec3(ctx, "p1", p1)
        self.yaw0 = _check_real(ctx, "yaw0", yaw0)
        self.yaw1 = _check_real(ctx, "yaw1", yaw1)
        self.t0 = _check_real(ctx, "t0", t0)
        self.duration = _check_positive(ctx, "duration", duration, "s")
        h = _check_real(ctx, "apex_height", apex_height)
        if h < 0.0:
            raise _fail(ctx, "apex_height", apex_height, "a finite number >= 0 [m]")
        self.apex_height = h
        self.apex_z = max(self.p0[2], self.p1[2]) + h
        """Height of the apex (reached at mid-swing) [m]."""

        # position polynomials in s (ascending powers), one column per axis, degree 7
        coeffs = np.zeros((8, 3))
        dp = self.p1 - self.p0
        coeffs[0] = self.p0
        coeffs[: len(MIN_JERK)] += np.outer(MIN_JERK, dp)
        z0, z1 = self.p0[2], self.p1[2]
        b = -120.0 * (z1 - z0)  # z'(1/2) = 0: g(1/2) b = -(z1 - z0) sigma'(1/2), g(1/2) = 1/64
        a = 64.0 * (self.apex_z - 0.5 * (z0 + z1)) - 0.5 * b  # z(1/2) = apex_z
        bump = P.polymul(_BUMP, [a, b])
        coeffs[: len(bump), 2] += bump
        self._pos = PolyTriple(coeffs)
        self.delta_yaw = wrap_angle(self.yaw1 - self.yaw0)
        self._sig = PolyTriple(MIN_JERK)

    @classmethod
    def from_footsteps(
        cls,
        start: Footstep,
        target: Footstep,
        t0: float,
        duration: float,
        apex_height: float = 0.05,
    ) -> SwingTrajectory:
        """Swing from footstep ``start`` to footstep ``target`` (same foot)."""
        if start.side != target.side:
            raise _fail(
                "SwingTrajectory.from_footsteps",
                "target.side",
                target.side,
                f"the side of start, {start.side!r}",
            )
        return cls(
            start.position, start.yaw, target.position, target.yaw, t0, duration, apex_height
        )

    @property
    def t1(self) -> float:
        """Touch-down time [s]."""
        return self.t0 + self.duration

    def _s(self, t: float) -> tuple[float, bool]:
        t = _check_real("SwingTrajectory", "t", t)
        s = (t - self.t0) / self.duration
        if s <= 0.0:
            return 0.0, False
        if s >= 1.0:
            return 1.0, False
        return s, True

    def position(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration at ``t`` [s]: ``(p [m], pd [m/s], pdd [m/s^2])``."""
        s, inside = self._s(t)
        p, dp, ddp = self._pos(s)
        if not inside:
            return p, np.zeros(3), np.zeros(3)
        T = self.duration
        return p, dp / T, ddp / T**2

    def yaw(self, t: float) -> tuple[float, float, float]:
        """Yaw, yaw rate and yaw acceleration at ``t`` [s]: ``(psi [rad], [rad/s], [rad/s^2])``."""
        s, inside = self._s(t)
        sig, dsig, ddsig = self._sig.scalars(s)
        psi = self.yaw0 + self.delta_yaw * sig
        if not inside:
            return psi, 0.0, 0.0
        T = self.duration
        return psi, self.delta_yaw * dsig / T, self.delta_yaw * ddsig / T**2

    def orientation(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Sole orientation at ``t`` [s]: ``(R (3x3), omega [rad/s], omega_dot [rad/s^2])``.

        ``R = Rz(psi)``; ``omega`` and ``omega_dot`` are world-frame vectors ``[0, 0, psi_dot]``
        and ``[0, 0, psi_ddot]`` (rotation about world z only, so these are exact).
        """
        psi, wd, wdd = self.yaw(t)
        return rot_z(psi), np.array([0.0, 0.0, wd]), np.array([0.0, 0.0, wdd])

    def homogeneous(self, t: float) -> np.ndarray:
        """Sole pose at ``t`` [s] as a 4x4 transform (world <- sole)."""
        T = np.eye(4)
        T[:3, :3] = self.orientation(t)[0]
        T[:3, 3] = self.position(t)[0]
        return T

    def __repr__(self) -> str:
        return (
            f"SwingTrajectory(p0={self.p0.tolist()}, yaw0={self.yaw0:.4f}, "
            f"p1={self.p1.tolist()}, yaw1={self.yaw1:.4f}, t0={self.t0}, "
            f"duration={self.duration}, "
            f"apex_height={self.apex_height})"
        )
