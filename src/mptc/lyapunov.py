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

from dataclasses import dataclass

import numpy as np

from mptc.stack import StackedTerms, TaskTerms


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


def commanded(terms: list[TaskTerms], tau_cmd: np.ndarray) -> LyapunovSample:
    """V_k, V, Vdot_des and the commanded rates of eqs. (26)-(30) for the torque tau_cmd."""
    n = len(terms)
    V_k = np.empty(n)
    psi = np.empty(n)
    des = np.empty(n)
    cmd = np.empty(n)
    for i, tt in enumerate(terms):
        ev, law = tt.ev, tt.entry.law
        xd = ev.xd_err
        V_k[i] = 0.5 * xd @ tt.ts.Mk @ xd + 0.5 * ev.x_err @ law.K @ ev.x_err
        psi[i] = tt.entry.weight
        des[i] = -xd @ law.D @ xd
        cmd[i] = xd @ (tt.f_passive - tt.ts.T @ tau_cmd)
    Vdot_des = float(psi @ des)
    Vdot_cmd_err = float(psi @ cmd)
    return LyapunovSample(
        V_k, psi, float(psi @ V_k), Vdot_des, Vdot_cmd_err, Vdot_des + Vdot_cmd_err, cmd
    )


def commanded_stacked(st: StackedTerms, tau_cmd: np.ndarray) -> LyapunovSample:
    """:func:`commanded` on the stacked rows of one tick (same values, a few numpy calls)."""
    lay = st.layout
    xd = st.xd_err
    P = np.empty((3, lay.n))
    # row 0: 2 V_k density, row 1: xd^T D xd density, row 2: xd^T (f_passive - T tau) density
    np.multiply(xd, st.ts.Mk.dot(xd), out=P[0])
    P[0] += st.x_err * lay.K.dot(st.x_err)
    np.multiply(xd, lay.D.dot(xd), out=P[1])
    np.multiply(xd, st.f_passive - st.ts.T.dot(tau_cmd), out=P[2])
    R = P.dot(lay.S)  # per-task sums (3, n_tasks)
    psi = lay.psi.copy()
    V2, des, cmd = R.dot(psi).tolist()
    V_k = 0.5 * R[0]
    Vdot_des = -des
    return LyapunovSample(V_k, psi, 0.5 * V2, Vdot_des, cmd, Vdot_des + cmd, R[2])


def actual_rate(terms: list[TaskTerms], qdd: np.ndarray, v: np.ndarray) -> float:
    """The actual Vdot from the simulated accelerations ``qdd`` (see module docstring)."""
    total = 0.0
    for tt in terms:
        ev, ts, law = tt.ev, tt.ts, tt.entry.law
        xd = ev.xd_err
        xdd_err = ev.xdd_ref - ev.J @ qdd - ev.Jdot @ v
        total += tt.entry.weight * (xd @ ts.Mk @ xdd_err + xd @ ts.Ck @ xd + ev.x_err @ law.K @ xd)
    return float(total)


def actual_rate_stacked(st: StackedTerms, qdd: np.ndarray, v: np.ndarray) -> float:
    """:func:`actual_rate` on the stacked rows of one tick (same value, a few numpy calls).

    C_k xd_k = M_k y_k with the y of :class:`mptc.stack.StackedTerms` (only the diagonal
    blocks of the stacked C act), and Mk is block diagonal, so every task's
    xd_k^T (M_k xdd_err_k + C_k xd_k) + x_k^T K_k xd_k is a sum over its rows of one vector.
    """
    lay = st.layout
    xd = st.xd_err
    z = st.xdd_ref - st.J.dot(qdd)
    z -= st.Jdot.dot(v)
    z += st._y
    dens = xd * st.ts.Mk.dot(z)
    dens += st.x_err * lay.K.dot(xd)
    return float(dens.dot(lay.psi_rows))
