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


def commanded(st: StackedTerms, tau_cmd: np.ndarray) -> LyapunovSample:
    """V_k, V, Vdot_des and the commanded rates of eqs. (26)-(30) for the torque tau_cmd, from
    the stacked rows of one tick (per-task sums as one product with the row-to-task map S)."""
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
