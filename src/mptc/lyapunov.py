"""Lyapunov / passivity analysis of Sec. III, evaluated at every control tick.

For each task k: V_k = 1/2 xd_err^T M_k xd_err + 1/2 x_err^T K_k x_err (eq. 13), and the
overall V = sum psi_k V_k (eq. 26). Its rate splits as (eqs. 27-33)

    Vdot = Vdot_des + Vdot_cmd_err + Vdot_real,
    Vdot_des     = -sum psi_k xd_err_k^T D_k xd_err_k           (purely dissipative)
    Vdot_cmd_err = xd_err^T Psi (f_des - T tau_cmd)             (eq. 29)
    Vdot_cmd     = Vdot_des + Vdot_cmd_err                      (eq. 30)
    Vdot_real    = Vdot - Vdot_cmd                              (eqs. 32, 33)

where f_des is each task's passive force of eq. (17) (for an ID task: with its reference
impedance, so Vdot_cmd_err shows what the ID law gives up) and Vdot is the *actual* rate,
computed from the simulated accelerations:

    Vdot = sum psi_k [xd_err^T M_k xdd_err + xd_err^T C_k xd_err + x_err^T K_k xd_err],

using Mdot_k = C_k + C_k^T (eq. 10). This treats xd_err as the rate of x_err, which is exact
for joint and position coordinates and for orientation rows with isotropic stiffness.
With the exact model, Vdot_real = xd_err^T Psi T (tau_cmd - tau_actual) (eq. 33:
f_err = f_des - T tau = f_err_cmd + T (tau_cmd - tau_actual)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from mptc.stack import StackedTerms


@dataclass
class LyapunovSample:
    """The analysis at one tick; per-task arrays follow the stack's order."""

    V_k: np.ndarray
    psi: np.ndarray
    V: float
    Vdot_des: float
    Vdot_cmd_err: float
    Vdot_cmd: float
    Vdot_k_cmd_err: np.ndarray
    #: None when every field is finite; else why not (a value beyond the double range)
    note: str | None = None

    @property
    def finite(self) -> bool:
        """True when V, V_k and every rate are finite numbers."""
        return self.note is None


def commanded(st: StackedTerms, tau_cmd: np.ndarray) -> LyapunovSample:
    """V_k, V, Vdot_des and the commanded rates of eqs. (26)-(30) for the torque tau_cmd, from
    the stacked rows of one tick (per-task sums as one product with the row-to-task map S).

    At extreme states (velocities of ~1e100 and more: the torque is still finite, the products
    xd_err^T M_k xd_err, xd_err^T f are not) the products overflow; the sample is then
    evaluated with every vector scaled to unit size first (:func:`_commanded_scaled`), so it is
    finite whenever the values are representable, and otherwise says why in ``note`` (the
    values beyond the range are +-inf; V, V_k and Vdot_des are never NaN)."""
    out = _commanded_direct(st, tau_cmd)
    # one finite sum proves every field finite (a NaN or inf entry makes it non-finite; a
    # finite overflow only sends a good sample through the scaled path)
    total = out.V + out.Vdot_des + out.Vdot_cmd_err + out.Vdot_cmd
    if math.isfinite(total + sum(out.Vdot_k_cmd_err.tolist()) + sum(out.V_k.tolist())):
        return out
    return _commanded_scaled(st, tau_cmd)


def _commanded_direct(st: StackedTerms, tau_cmd: np.ndarray) -> LyapunovSample:
    """:func:`commanded` in plain products (the hot path)."""
    xd = st.xd_err
    P = np.empty((3, st.layout.n))
    # row 0: 2 V_k density, row 1: xd^T D xd density, row 2: xd^T (f_passive - T tau) density
    np.multiply(xd, st.ts.Mk.dot(xd), out=P[0])
    P[0] += st.x_err * st.layout.K.dot(st.x_err)
    np.multiply(xd, st.layout.D.dot(xd), out=P[1])
    np.multiply(xd, st.f_passive - st.ts.T.dot(tau_cmd), out=P[2])
    R = P.dot(st.layout.S)  # per-task sums (3, n_tasks)
    psi = st.layout.psi.copy()
    V2, des, cmd = R.dot(psi).tolist()
    V_k = 0.5 * R[0]
    Vdot_des = -des
    return LyapunovSample(V_k, psi, 0.5 * V2, Vdot_des, cmd, Vdot_des + cmd, R[2])


def _unit(x: np.ndarray) -> tuple[np.ndarray, float]:
    """(x / s, s) with s = max |x| (s = 1 for a zero vector; s = inf if x is not finite)."""
    s = float(np.abs(x).max(initial=0.0))
    if s == 0.0 or not math.isfinite(s):
        return x, 1.0 if s == 0.0 else s
    return x / s, s


def _commanded_scaled(st: StackedTerms, tau_cmd: np.ndarray) -> LyapunovSample:
    """:func:`commanded` with xd_err, x_err and the force residual f_passive - T tau_cmd
    scaled to unit size: per-task sums in the unit scale, the scales multiplied in last
    (a zero sum stays zero). Non-finite results get a ``note``."""
    S, psi = st.layout.S, st.layout.psi.copy()
    xs, a = _unit(st.xd_err)
    es, b = _unit(st.x_err)
    rs, c = _unit(st.f_passive - st.ts.T.dot(tau_cmd))
    with np.errstate(over="ignore", invalid="ignore"):
        kin = (xs * st.ts.Mk.dot(xs)).dot(S)  # 2 V_k kinetic / a^2
        pot = (es * st.layout.K.dot(es)).dot(S)  # 2 V_k potential / b^2
        dis = (xs * st.layout.D.dot(xs)).dot(S)  # xd^T D xd / a^2
        cmd_s = (xs * rs).dot(S)  # Vdot_k_cmd_err / (a c)
        V_k = 0.5 * (kin * a * a + pot * b * b)
        Vk_cmd = cmd_s * a * c
        V = float(psi.dot(kin) * a * a + psi.dot(pot) * b * b) * 0.5
        Vdot_des = -float(psi.dot(dis) * a * a)
        Vdot_cmd_err = float(psi.dot(cmd_s) * a * c)
        # Vdot_des + Vdot_cmd_err as one sum in the scale a
        Vdot_cmd = float((-(psi.dot(dis) * a) + psi.dot(cmd_s) * c) * a)
    note = None
    values = [V, Vdot_des, Vdot_cmd_err, Vdot_cmd]
    if not (
        all(math.isfinite(x) for x in values)
        and np.isfinite(V_k).all()
        and np.isfinite(Vk_cmd).all()
    ):
        note = (
            f"t={st.t}: the Lyapunov sample exceeds the double range at this state "
            f"(max |xd_err| = {a:.3g}, max |x_err| = {b:.3g}, max |f_passive - T tau| = {c:.3g}): "
            "the state is far outside any physical range; V and its rates are not representable "
            "although the torque is finite"
        )
    return LyapunovSample(V_k, psi, V, Vdot_des, Vdot_cmd_err, Vdot_cmd, Vk_cmd, note)


def actual_rate_stacked(st: StackedTerms, qdd: np.ndarray, v: np.ndarray) -> float:
    """The actual Vdot from the simulated accelerations ``qdd`` (module docstring).

    C_k xd_k = M_k y_k with y the task space's ``coriolis_accel`` and Mk block diagonal, so
    every task's xd_k^T (M_k xdd_err_k + C_k xd_k) + x_k^T K_k xd_k is a sum over its rows.
    """
    xd = st.xd_err
    z = st.xdd_ref - st.J.dot(qdd)
    z -= st.Jdot.dot(v)
    z += st.ts.coriolis_accel
    dens = xd * st.ts.Mk.dot(z)
    dens += st.x_err * st.layout.K.dot(xd)
    return float(dens.dot(st.layout.psi_rows))


#: the actual rate of a tick (eq. 32's Vdot)
actual_rate = actual_rate_stacked
