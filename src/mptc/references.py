"""Task references x_ref(t), xdot_ref(t), xddot_ref(t).

Vector references (joint angles [rad], positions [m], any task coordinates) implement
``VectorReference.__call__(t) -> (x, xd, xdd)``. Orientation references give a rotation
matrix, the angular velocity and acceleration in world axes [rad/s, rad/s^2].
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
import pinocchio as pin

from mptc.errors import TaskReferenceError

# the shortest duration [s] a trajectory accepts (its accelerations scale with 1/duration^2);
# one constant with the scenario schema's min_jerk duration and grab pull_time (mptc.reals)
from mptc.reals import DURATION, RAMP, TIME, Real

Triple = tuple[np.ndarray, np.ndarray, np.ndarray]


def _vec(name: str, value: object, size: int | None = None) -> np.ndarray:
    raw = np.asarray(value) if not isinstance(value, np.ndarray) else value
    if raw.dtype.kind not in "biuf":
        try:  # e.g. a list of Decimals (object array); strings and complex numbers are refused
            if raw.dtype.kind in "USVcM" or isinstance(value, (str, bytes)):
                raise TypeError
            raw = raw.astype(float)
        except (TypeError, ValueError):
            raise TaskReferenceError(
                f"{name} must be a finite number or vector of numbers, got {value!r}"
            ) from None
    arr = np.atleast_1d(np.asarray(raw, dtype=float))
    if arr.ndim != 1 or not np.isfinite(arr).all():
        raise TaskReferenceError(f"{name} must be a finite vector, got {value!r}")
    if size is not None:
        if arr.size == 1 and size > 1:
            arr = np.full(size, float(arr[0]))
        elif arr.size != size:
            raise TaskReferenceError(f"{name} must have {size} entries, got {arr.size}")
    return arr


def _time(name: str, value: object, within: Real = TIME) -> float:
    """``value`` [s] as a float within ``within`` (the range the schema's key also has,
    :mod:`mptc.reals`). Raises TaskReferenceError naming ``name``."""
    return within.check(value, name, TaskReferenceError)


class VectorReference(ABC):
    """A reference trajectory of a task coordinate vector."""

    size: int

    @abstractmethod
    def __call__(self, t: float) -> Triple:
        """(x_ref, xdot_ref, xddot_ref) at time t [s]."""


class Constant(VectorReference):
    """Constant setpoint: regulation (x_ref = value, xdot_ref = xddot_ref = 0)."""

    def __init__(self, value: object) -> None:
        self.value = _vec("constant reference value", value)
        self.size = self.value.size
        self._zero = np.zeros(self.size)

    def __call__(self, t: float) -> Triple:
        return self.value, self._zero, self._zero


class MinimumJerk(VectorReference):
    """Minimum-jerk point-to-point motion from ``start`` to ``goal`` over ``duration`` [s].

    s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5, tau = (t - t_start) / duration, clamped to [0, 1]:
    zero velocity and acceleration at both ends (Flash and Hogan, 1985).
    """

    def __init__(self, start: object, goal: object, t_start: float, duration: float) -> None:
        self.start = _vec("min_jerk start", start)
        self.goal = _vec("min_jerk goal", goal, self.start.size)
        self.t_start = _time("min_jerk t_start", t_start)
        self.duration = _time("min_jerk duration", duration, DURATION)
        self.size = self.start.size

    def __call__(self, t: float) -> Triple:
        T = self.duration
        tau = min(max((t - self.t_start) / T, 0.0), 1.0)
        s = tau**3 * (10 - 15 * tau + 6 * tau**2)
        ds = 30 * tau**2 * (1 - tau) ** 2 / T
        dds = 60 * tau * (1 - 3 * tau + 2 * tau**2) / T**2
        d = self.goal - self.start
        return self.start + s * d, ds * d, dds * d


class Sinusoid(VectorReference):
    """x_ref = offset + r(t) amplitude sin(2 pi f t + phase), per component (f in Hz).

    ``ramp`` [s] > 0 fades the amplitude in with the minimum-jerk profile r(t) (r = 1 after
    ``ramp``), so a robot at rest can start following without a velocity step.
    """

    def __init__(
        self,
        offset: object,
        amplitude: object,
        frequency: object,
        phase: object = 0.0,
        ramp: float = 0.0,
    ) -> None:
        self.offset = _vec("sine offset", offset)
        n = self.offset.size
        self.amplitude = _vec("sine amplitude", amplitude, n)
        self.omega = 2 * np.pi * _vec("sine frequency", frequency, n)
        self.phase = _vec("sine phase", phase, n)
        self.ramp = _time("sine ramp", ramp, RAMP)
        self.size = n

    def __call__(self, t: float) -> Triple:
        arg = self.omega * t + self.phase
        s, c = np.sin(arg), np.cos(arg)
        a, w = self.amplitude, self.omega
        if self.ramp > 0.0 and t < self.ramp:
            T = self.ramp
            u = max(t, 0.0) / T
            r = u**3 * (10 - 15 * u + 6 * u**2)
            dr = 30 * u**2 * (1 - u) ** 2 / T
            ddr = 60 * u * (1 - 3 * u + 2 * u**2) / T**2
            return (
                self.offset + r * a * s,
                a * (dr * s + r * w * c),
                a * (ddr * s + 2 * dr * w * c - r * w * w * s),
            )
        return self.offset + a * s, a * w * c, -a * w * w * s


class OrientationReference:
    """R_ref(t) = exp(axis * angle(t)) R0: a constant rotation, or rotation about one fixed
    world axis driven by a scalar trajectory, so omega_ref = axis angle_dot exactly."""

    def __init__(
        self, R0: np.ndarray, axis: object = None, angle: VectorReference | None = None
    ) -> None:
        try:
            R0 = np.asarray(R0, dtype=float)
        except (TypeError, ValueError):
            R0 = np.full(1, np.nan)
        if (
            R0.shape != (3, 3)
            or not np.isfinite(R0).all()
            or not np.allclose(R0 @ R0.T, np.eye(3), atol=1e-6)
            or np.linalg.det(R0) <= 0
        ):
            raise TaskReferenceError(
                f"orientation reference must be a 3x3 rotation matrix, got {R0!r}"
            )
        self.R0 = R0
        if angle is not None:
            if not isinstance(angle, VectorReference) or angle.size != 1:
                raise TaskReferenceError("orientation angle trajectory must be scalar")
            ax = _vec("rotation axis", axis, 3)
            n = np.linalg.norm(ax)
            if n == 0:
                raise TaskReferenceError("rotation axis must be non-zero")
            self.axis = ax / n
        self.angle = angle

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self.angle is None:
            z = np.zeros(3)
            return self.R0, z, z
        th, dth, ddth = self.angle(t)
        R = pin.exp3(self.axis * th[0]) @ self.R0
        return R, self.axis * dth[0], self.axis * ddth[0]


def rpy_to_matrix(rpy: object) -> np.ndarray:
    """Rotation matrix from roll, pitch, yaw [rad] (R = Rz(yaw) Ry(pitch) Rx(roll))."""
    r = _vec("rpy", rpy, 3)
    return pin.rpy.rpyToMatrix(r[0], r[1], r[2])


class LiveTarget(VectorReference):
    """A target set from the user's own loop (:meth:`set`), e.g. from another program: the
    reference is whatever was set last, whatever t. Safe to call between ticks: one tuple is
    swapped, so a tick reads either the old or the new target, never a mix."""

    def __init__(self, x: object, xd: object = None, xdd: object = None) -> None:
        self.size = _vec("target", x).size
        self.set(x, xd, xdd)

    def set(self, x: object, xd: object = None, xdd: object = None) -> None:
        """x [task units], xd (default 0), xdd (default 0), each of :attr:`size` entries."""
        n = self.size
        xs = _vec("target", x, n)
        xds = np.zeros(n) if xd is None else _vec("target velocity", xd, n)
        xdds = np.zeros(n) if xdd is None else _vec("target acceleration", xdd, n)
        self._triple = (xs, xds, xdds)

    def __call__(self, t: float) -> Triple:
        return self._triple


class LiveOrientation(OrientationReference):
    """An orientation target set from the user's own loop (:meth:`set`): rotation R (3x3),
    angular velocity w and acceleration wd [rad/s, rad/s^2] in world axes."""

    def __init__(self, R: np.ndarray, w: object = None, wd: object = None) -> None:
        super().__init__(R)
        self.set(R, w, wd)

    def set(self, R: np.ndarray, w: object = None, wd: object = None) -> None:
        OrientationReference(R)  # validates the rotation (TaskReferenceError)
        Rm = np.array(R, dtype=float)
        ws = np.zeros(3) if w is None else _vec("target angular velocity", w, 3)
        wds = np.zeros(3) if wd is None else _vec("target angular acceleration", wd, 3)
        self._triple = (Rm, ws, wds)

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self._triple
