"""DCM walking-pattern generator at constant CoM height.

After J. Englsberger, C. Ott, A. Albu-Schaeffer, "Three-Dimensional Bipedal Walking Control
Based on Divergent Component of Motion", IEEE Transactions on Robotics 31(2):355-368, 2015
(below "[E15]"; equation numbers are not quoted, the relations are named instead).

Model ([E15], DCM and VRP definitions), with a constant time constant
``b = sqrt(z0 / g) = 1 / omega`` [s]::

    xi     = c + b c_dot                    divergent component of motion (DCM) [m]
    c_dot  = -(c - xi) / b                  stable CoM dynamics, driven by the DCM
    xi_dot = (xi - r_vrp) / b               unstable DCM dynamics, driven by the VRP
    r_vrp  = xi - b xi_dot                  virtual repellent point [m]
    r_ecmp = r_vrp - [0, 0, z0]             enhanced CMP (= CoP on flat ground without
                                            centroidal angular momentum)

This module uses the **3-D VRP version**: the VRP waypoint of step ``j`` is the stance
foothold lifted by the CoM height, ``r_vrp,j = p_stance,j + [0, 0, z0]``, so on flat ground
the CoM stays at height z0 above the soles, and on uneven footholds (stairs) the CoM
height follows the footholds (b stays constant, as in [E15]). The 2-D CoP version is the
x-y part of the same plan with the CoP = eCMP = :meth:`DCMPlan.ecmp`.

Trajectory generation ([E15], DCM trajectory generation with continuous double support):

1. Piecewise-constant VRP plan: waypoint ``r_j`` during single support ``SS_j``, final VRP
   ``r_end`` = midpoint of the final feet + [0, 0, z0]. The virtual transition from
   ``r_{j-1}`` to ``r_j`` happens a fraction ``ds_split`` (alpha) into the double support
   between them, so every virtual step lasts ``T = t_ss + t_ds``.
2. Backward recursion from the end: ``xi_eos,N-1 = r_end`` and
   ``xi_eos,j-1 = r_j + exp(-T / b) (xi_eos,j - r_j)``.
3. Single support: ``xi(t) = r_j + exp((t - t_eos,j) / b) (xi_eos,j - r_j)`` (exact
   solution of the DCM dynamics with the VRP on the stance foot).
4. Double support (the "DS" interpolation of [E15]): a polynomial in time from the DCM state
   at the end of ``SS_{j-1}`` to the state at the start of ``SS_j``, matching position and
   velocity (``"cubic"``, so the VRP is continuous) or position, velocity and acceleration
   (``"quintic"``, the default: VRP continuous with continuous derivative).
5. Start and stop: the CoM starts at rest, ``xi(0) = c(0)`` (between the initial feet by
   default), ``xi_dot(0) = 0``; the initial double support polynomial joins that state to
   ``SS_0``. The final double support has two polynomial pieces: over its first
   ``min(t_ds, t_final / 2)`` the DCM is brought to rest at ``r_end`` (like an ordinary
   double support, the VRP moving from the last stance foot to ``r_end``); over the rest a
   rest-to-rest bump ``r_end + k tau^3 (T2 - tau)^3`` (``k tau^2 (T2 - tau)^2`` for
   "cubic") whose amplitude k is chosen so that the CoM reaches ``r_end`` exactly at the end
   of the walk. Hence xi_dot = c_dot = c_ddot = 0 there and the robot ends at rest above the
   centre of the final feet. (A single polynomial over a long t_final overshoots; a stop
   shorter than ~3 b, i.e. t_final < ~1 s for Talos, needs a large bump and the VRP moves
   outwards -- :class:`DCMPlan` refuses t_final < 2 b.)
6. CoM: ``c_dot = -(c - xi) / b`` is integrated exactly (closed form): for an exponential
   DCM segment ``xi = r + A e^{tau/b}`` the CoM is ``r + A/2 e^{tau/b} + C e^{-tau/b}``; for a
   polynomial DCM ``p(tau)`` it is ``q(tau) + C e^{-tau/b}`` with ``q = sum_k (-b)^k p^(k)``
   (``(1 + b d/dt) q = p``). So ``com(t)`` returns c, c_dot, c_ddot that satisfy the
   dynamics to round-off and are exact derivatives of one another.

Before t = 0 the plan is at rest in its initial state; after the end of the walk the DCM
stays at ``r_end`` and the CoM follows the same exact dynamics.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.polynomial import polynomial as P

from mptc.walking.footsteps import _check_positive, _check_real, _fail
from mptc.walking.poly import PolyTriple
from mptc.walking.schedule import WalkSchedule

GRAVITY = 9.81  # [m/s^2]
_EZ = np.array([0.0, 0.0, 1.0])


# ---------------------------------------------------------------------------- segments
class _ExpSegment:
    """``xi(tau) = r + A e^{tau/b}``; CoM ``x = r + A/2 e^{tau/b} + C e^{-tau/b}``."""

    def __init__(
        self, t0: float, t1: float, r: np.ndarray, A: np.ndarray, b: float, x0: np.ndarray
    ) -> None:
        self.t0, self.t1, self.r, self.A, self.b = t0, t1, r, A, b
        self.C = x0 - r - 0.5 * A

    def dcm(self, tau: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        e = math.exp(tau / self.b) * self.A
        return self.r + e, e / self.b, e / self.b**2

    def com(self, tau: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        b = self.b
        e = 0.5 * math.exp(tau / b) * self.A
        f = math.exp(-tau / b) * self.C
        return self.r + e + f, (e - f) / b, (e + f) / b**2


def _particular(coeffs: np.ndarray, b: float) -> np.ndarray:
    """Coefficients of ``q = sum_k (-b)^k p^(k)``, the polynomial solution of (1 + b d/dt) q = p."""
    q = np.zeros_like(coeffs)
    d = coeffs.copy()
    k = 0
    while d.shape[0] > 0 and np.any(d):
        q[: d.shape[0]] += (-b) ** k * d
        d = P.polyder(d, 1) if d.shape[0] > 1 else np.zeros((0, coeffs.shape[1]))
        k += 1
    return q


class _PolySegment:
    """``xi(tau) = p(tau)`` (polynomial); CoM ``x = q(tau) + C e^{-tau/b}``."""

    def __init__(self, t0: float, t1: float, coeffs: np.ndarray, b: float, x0: np.ndarray) -> None:
        self.t0, self.t1, self.b = t0, t1, b
        self.p = PolyTriple(coeffs)
        q = _particular(coeffs, b)
        self.q = PolyTriple(q)
        self.C = x0 - q[0]

    def dcm(self, tau: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.p(tau)

    def com(self, tau: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        b = self.b
        f = math.exp(-tau / b) * self.C
        q, dq, ddq = self.q(tau)
        return q + f, dq - f / b, ddq + f / b**2


def _deriv_row(degree: int, order: int, tau: float) -> np.ndarray:
    """Row r with r @ coeffs = p^(order)(tau) for a polynomial of ``degree`` (ascending powers)."""
    row = np.zeros(degree + 1)
    for n in range(order, degree + 1):
        row[n] = math.perm(n, order) * tau ** (n - order)
    return row


def _hermite(
    T: float,
    start: list[np.ndarray],
    end: list[np.ndarray],
    extra: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """Polynomial coefficients (deg+1, 3) on [0, T] matching derivatives 0..m-1 at both ends
    (``start``/``end`` lists of m vectors), plus one optional extra linear condition."""
    m = len(start)
    degree = 2 * m - 1 + (1 if extra is not None else 0)
    rows = [_deriv_row(degree, k, 0.0) for k in range(m)]
    rows += [_deriv_row(degree, k, T) for k in range(m)]
    rhs = list(start) + list(end)
    if extra is not None:
        rows.append(extra[0])
        rhs.append(extra[1])
    return np.linalg.solve(np.array(rows), np.array(rhs))


# ---------------------------------------------------------------------------- plan
@dataclass(frozen=True)
class DCMSamples:
    """A DCM plan sampled on a time grid (arrays for plotting); rows follow ``t``.

    Attributes: ``t`` (n,) [s]; ``dcm``, ``vrp``, ``ecmp``, ``com`` (n, 3) [m];
    ``dcm_dot``, ``com_dot`` (n, 3) [m/s]; ``com_ddot`` (n, 3) [m/s^2].
    """

    t: np.ndarray
    dcm: np.ndarray
    dcm_dot: np.ndarray
    vrp: np.ndarray
    ecmp: np.ndarray
    com: np.ndarray
    com_dot: np.ndarray
    com_ddot: np.ndarray


class DCMPlan:
    """DCM / CoM / VRP reference of a :class:`WalkSchedule` at constant CoM height (module doc).

    Args:
        schedule: footsteps and timing of the walk.
        z0: CoM height above the soles [m], > 0 (Talos at half_sitting: 0.87 m).
        g: gravity [m/s^2], > 0.
        ds_polynomial: ``"quintic"`` (default; DCM C2, VRP C1) or ``"cubic"`` (DCM C1,
            VRP C0) double-support interpolation.
        ds_split: fraction alpha in [0, 1] of each double support before the virtual VRP
            transition (0.5: the VRP moves mid-way through the double support).
        com_init: initial CoM position (3,) [m], at rest; default: midpoint of the two
            initial feet + [0, 0, z0].

    Raises:
        ConfigurationError: a parameter out of range (named in the message), or
            ``schedule.t_final < 2 b`` (0.6 s for z0 = 0.87 m): too short to stop.
    """

    def __init__(
        self,
        schedule: WalkSchedule,
        z0: float = 0.87,
        g: float = GRAVITY,
        ds_polynomial: Literal["quintic", "cubic"] = "quintic",
        ds_split: float = 0.5,
        com_init: np.ndarray | None = None,
    ) -> None:
        ctx = "DCMPlan"
        if not isinstance(schedule, WalkSchedule):
            raise _fail(ctx, "schedule", schedule, "a mptc.walking.WalkSchedule")
        self.schedule = schedule
        self.z0 = _check_positive(ctx, "z0", z0, "m")
        self.g = _check_positive(ctx, "g", g, "m/s^2")
        if ds_polynomial not in ("quintic", "cubic"):
            raise _fail(ctx, "ds_polynomial", ds_polynomial, "'quintic' or 'cubic'")
        self.ds_polynomial = ds_polynomial
        alpha = _check_real(ctx, "ds_split", ds_split)
        if not 0.0 <= alpha <= 1.0:
            raise _fail(ctx, "ds_split", ds_split, "a fraction in [0, 1]")
        self.ds_split = alpha
        self.omega = math.sqrt(self.g / self.z0)
        """Natural frequency of the LIP, sqrt(g / z0) [1/s]."""
        self.b = 1.0 / self.omega
        """DCM time constant b = sqrt(z0 / g) [s]."""

        if schedule.t_final < 2.0 * self.b:
            raise _fail(
                ctx,
                "schedule.t_final",
                schedule.t_final,
                f">= 2 b = {2.0 * self.b:.3f} s for z0 = {self.z0} m (a shorter stop needs "
                f"a VRP far outside the feet to bring the CoM to rest)",
            )
        fs = schedule.footsteps
        n = schedule.n_steps
        lift = self.z0 * _EZ
        if com_init is None:
            x0 = 0.5 * (fs[0].position + fs[1].position) + lift
        else:
            try:
                x0 = np.array(com_init, dtype=float).reshape(-1)
            except (TypeError, ValueError):
                raise _fail(ctx, "com_init", com_init, "a finite 3-vector [m]") from None
            if x0.shape != (3,) or not np.all(np.isfinite(x0)):
                raise _fail(ctx, "com_init", com_init, "a finite 3-vector [m]")
        self.com_init = x0.copy()
        self.dcm_init = x0.copy()
        """Initial DCM [m] (= initial CoM: the robot starts at rest)."""
        self.dcm_final = 0.5 * (fs[n].position + fs[n + 1].position) + lift
        """Final DCM = final VRP = final CoM [m]: above the centre of the final feet."""

        # 1-2: VRP waypoints and backward recursion of the end-of-step DCMs
        r = np.array([fs[j + 1].position + lift for j in range(n)])
        self.vrp_waypoints = np.vstack([r, self.dcm_final])
        """VRP waypoints [m], (N + 1, 3): stance footholds + [0, 0, z0], then the final VRP."""
        T_step = schedule.t_ss + schedule.t_ds
        eos = np.zeros((n, 3))
        eos[n - 1] = self.dcm_final
        for j in range(n - 1, 0, -1):
            eos[j - 1] = r[j] + math.exp(-T_step / self.b) * (eos[j] - r[j])
        self.dcm_eos = eos
        """End-of-step DCMs xi_eos,j of the piecewise-constant VRP plan [m], (N, 3)."""

        # 3: single-support exponentials (A_j = xi(t_start SS_j) - r_j)
        b = self.b
        A = []
        for j in range(n):
            t_s, t_e = schedule.step_times(j)
            t_eos = t_e + alpha * schedule.t_ds
            A.append(math.exp((t_s - t_eos) / b) * (eos[j] - r[j]))
        m = 3 if ds_polynomial == "quintic" else 2

        def ss_state(j: int, tau: float) -> list[np.ndarray]:
            e = math.exp(tau / b) * A[j]
            return [r[j] + e, e / b, e / b**2][:m]

        rest = [np.zeros(3)] * (m - 1)
        # 4-6: assemble segments in time order, integrating the CoM forward
        self._segments: list[_ExpSegment | _PolySegment] = []
        x = x0
        for kind, k, t0, t1 in schedule.phases:
            T = t1 - t0
            if kind == "single":
                self._segments.append(_ExpSegment(t0, t1, r[k], A[k], b, x))
            elif k < n:
                start = [x0] + rest if k == 0 else ss_state(k - 1, schedule.t_ss)
                self._segments.append(
                    _PolySegment(t0, t1, _hermite(T, start, ss_state(k, 0.0)), b, x)
                )
            else:  # final stop, two pieces (see module doc, item 5)
                t_mid = t0 + min(schedule.t_ds, 0.5 * T)
                stop = _hermite(t_mid - t0, ss_state(k - 1, schedule.t_ss), [self.dcm_final] + rest)
                self._segments.append(_PolySegment(t0, t_mid, stop, b, x))
                x = self._segments[-1].com(t_mid - t0)[0]
                T2 = t1 - t_mid
                self._segments.append(
                    _PolySegment(
                        t_mid,
                        t1,
                        _hermite(
                            T2,
                            [self.dcm_final] + rest,
                            [self.dcm_final] + rest,
                            extra=self._com_end_row(2 * m, T2, x),
                        ),
                        b,
                        x,
                    )
                )
            x = self._segments[-1].com(self._segments[-1].t1 - self._segments[-1].t0)[0]
        self._starts = [s.t0 for s in self._segments]
        self._after = _ExpSegment(schedule.duration, math.inf, self.dcm_final, np.zeros(3), b, x)
        self._last: tuple[float, tuple[np.ndarray, np.ndarray, np.ndarray]] | None = None

    def _com_end_row(
        self, degree: int, T: float, x_start: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Linear condition ``row @ coeffs = rhs`` for "CoM = dcm_final at tau = T" on a
        polynomial DCM segment of ``degree`` starting with CoM ``x_start``:
        ``x(T) = q(T) + (x_start - q(0)) e^{-T/b}`` with ``q = sum_k (-b)^k p^(k)``."""
        decay = math.exp(-T / self.b)
        row = np.zeros(degree + 1)
        for i in range(degree + 1):
            unit = np.zeros((degree + 1, 1))
            unit[i] = 1.0
            qc = _particular(unit, self.b)[:, 0]
            row[i] = P.polyval(T, qc) - qc[0] * decay
        return row, self.dcm_final - x_start * decay

    # ------------------------------------------------------------------ evaluation
    @property
    def duration(self) -> float:
        """Duration of the walk [s] (= schedule.duration)."""
        return self.schedule.duration

    @property
    def knots(self) -> np.ndarray:
        """Times [s] where the reference changes piece: 0, every phase boundary, the split of
        the final double support, and the end of the walk."""
        return np.array([seg.t0 for seg in self._segments] + [self.duration])

    def _segment(self, t: float) -> tuple[_ExpSegment | _PolySegment | None, float]:
        t = _check_real("DCMPlan", "t", t)
        if t < 0.0:
            return None, 0.0
        if t >= self.schedule.duration:
            return self._after, t - self.schedule.duration
        i = min(max(bisect.bisect_right(self._starts, t) - 1, 0), len(self._segments) - 1)
        seg = self._segments[i]
        return seg, t - seg.t0

    def _dcm3(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        last = self._last  # a control tick asks for dcm and vrp at the same t
        if last is not None and last[0] == t:
            return last[1]
        seg, tau = self._segment(t)
        out = (self.dcm_init.copy(), np.zeros(3), np.zeros(3)) if seg is None else seg.dcm(tau)
        for a in out:
            a.setflags(write=False)  # shared by the callers of one t
        self._last = (t, out)
        return out

    def dcm(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """DCM reference at ``t`` [s]: ``(xi [m], xi_dot [m/s])``, each (3,)."""
        xi, xid, _ = self._dcm3(t)
        return xi, xid

    def dcm_ddot(self, t: float) -> np.ndarray:
        """DCM acceleration [m/s^2] (continuous for ``ds_polynomial="quintic"``)."""
        return self._dcm3(t)[2]

    def vrp(self, t: float) -> np.ndarray:
        """VRP reference ``r_vrp = xi - b xi_dot`` at ``t`` [s], (3,) [m]."""
        xi, xid, _ = self._dcm3(t)
        return xi - self.b * xid

    def ecmp(self, t: float) -> np.ndarray:
        """eCMP ``r_vrp - [0, 0, z0]`` at ``t`` [s], (3,) [m]: the CoP reference on flat ground."""
        return self.vrp(t) - self.z0 * _EZ

    def com(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """CoM reference at ``t`` [s]: ``(c [m], c_dot [m/s], c_ddot [m/s^2])``, each (3,).

        Exact solution of ``c_dot = -(c - xi) / b`` (see module doc).
        """
        seg, tau = self._segment(t)
        if seg is None:
            return self.com_init.copy(), np.zeros(3), np.zeros(3)
        return seg.com(tau)

    def sample(self, dt: float = 0.005, t_end: float | None = None) -> DCMSamples:
        """Sample the plan on ``t = 0, dt, ..., t_end`` (default: the walk's duration) [s]."""
        dt = _check_positive("DCMPlan.sample", "dt", dt, "s")
        t_end = self.duration if t_end is None else _check_real("DCMPlan.sample", "t_end", t_end)
        t = np.arange(0.0, t_end + 0.5 * dt, dt)
        dcm = np.empty((t.size, 3))
        dcm_dot, com, com_dot, com_ddot = (np.empty_like(dcm) for _ in range(4))
        for i, ti in enumerate(t):
            dcm[i], dcm_dot[i] = self.dcm(ti)
            com[i], com_dot[i], com_ddot[i] = self.com(ti)
        vrp = dcm - self.b * dcm_dot
        return DCMSamples(t, dcm, dcm_dot, vrp, vrp - self.z0 * _EZ, com, com_dot, com_ddot)

    def __repr__(self) -> str:
        return (
            f"DCMPlan(n_steps={self.schedule.n_steps}, z0={self.z0}, b={self.b:.4f} s, "
            f"ds_polynomial={self.ds_polynomial!r}, duration={self.duration:.3f} s)"
        )
