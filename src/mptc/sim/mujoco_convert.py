"""MuJoCo <-> Pinocchio state, velocity, acceleration and force conventions.

All conversion happens in :func:`pin_to_mj_state`, :func:`mj_to_pin_state`
and :func:`mj_to_pin_acceleration`, on a joint index map built **by name**, :class:`MjIndexMap`:

=====================  ================================  ====================================
quantity               Pinocchio (controller, this API)  MuJoCo (inside)
=====================  ================================  ====================================
base position          q[0:3], world                     qpos[a:a+3], world (same)
base orientation       q[3:7] = (x, y, z, w)             qpos[a+3:a+7] = (w, x, y, z)
base linear velocity   v[0:3] = R^T pdot (base frame)    qvel[b:b+3] = pdot (world frame)
base angular velocity  v[3:6] = omega, base frame        qvel[b+3:b+6] = omega, base frame
joints                 order of ``robot.joint_names``    MuJoCo's order, matched by joint name
=====================  ================================  ====================================

So ``v_mj = X v_pin`` with ``X = blockdiag(R, I_3, I_n)``. Equal kinetic energy and power give
``M_pin = X^T M_mj X`` and ``tau_pin = X^T tau_mj``; differentiating ``v_mj = X v_pin`` gives
``qacc = X qdd_pin + Xdot v_pin`` with ``Xdot v_pin = [R (omega x v_lin); 0]``, hence
``nle_pin = X^T (qfrc_bias + M_mj Xdot v_pin)`` and
``qdd_pin[0:3] = R^T qacc[0:3] - omega x v_lin``. ``tests/test_mujoco.py`` checks all of this
against ``pin.crba`` / ``pin.nonLinearEffects`` at random states, and the velocity convention
against ``mj_integratePos``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from mptc.errors import ModelError
from mptc.extras import needs
from mptc.model import RobotModel

with needs("sim"):
    import mujoco


@dataclass(frozen=True)
class MjIndexMap:
    """Where each Pinocchio coordinate lives in MuJoCo's qpos / qvel (built by joint name)."""

    floating_base: bool
    nq: int  # Pinocchio sizes
    nv: int
    nq_mj: int  # MuJoCo sizes
    nv_mj: int
    free_qpos_adr: int  # qpos index of the free joint (7 entries), -1 without one
    free_dof_adr: int  # dof index of the free joint (6 entries), -1 without one
    root_body: int
    qpos_adr: np.ndarray  # (n_act,) MuJoCo qpos index of robot.joint_names[i]
    dof_adr: np.ndarray  # (n_act,) MuJoCo dof index of robot.joint_names[i]
    pin_q_idx: np.ndarray  # (n_act,) Pinocchio q index of robot.joint_names[i]
    pin_v_idx: np.ndarray  # (n_act,) Pinocchio v index of robot.joint_names[i]
    # entries i of the arrays above that are continuous joints: Pinocchio (cos, sin) at
    # pin_q_idx[i], pin_q_idx[i] + 1; MuJoCo one hinge angle
    cont: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))


def index_map(m: mujoco.MjModel, robot: RobotModel) -> MjIndexMap:
    """Build the map by name; raises ModelError when a joint is missing or of the wrong type."""
    free_q = free_v = -1
    root_body = 1 if m.nbody > 1 else 0
    if robot.floating_base:
        free = [j for j in range(m.njnt) if int(m.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_FREE)]
        if len(free) != 1:
            raise ModelError(
                f"{robot.name}: the MuJoCo model has {len(free)} free joints, expected 1"
            )
        free_q, free_v = int(m.jnt_qposadr[free[0]]), int(m.jnt_dofadr[free[0]])
        root_body = int(m.jnt_bodyid[free[0]])
    qadr, vadr = [], []
    for n in robot.joint_names:
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)
        if j < 0:
            raise ModelError(f"{robot.name}: joint {n!r} is not in the MuJoCo model")
        if int(m.jnt_type[j]) not in (
            int(mujoco.mjtJoint.mjJNT_HINGE),
            int(mujoco.mjtJoint.mjJNT_SLIDE),
        ):
            raise ModelError(f"{robot.name}: MuJoCo joint {n!r} is not a hinge or slide joint")
        qadr.append(int(m.jnt_qposadr[j]))
        vadr.append(int(m.jnt_dofadr[j]))
    pq, pv = robot.joint_indices(robot.joint_names)
    n_mapped = (6 if robot.floating_base else 0) + len(vadr)
    if n_mapped != m.nv:
        raise ModelError(
            f"{robot.name}: the MuJoCo model has nv={m.nv} but the Pinocchio model maps only "
            f"{n_mapped} (nv={robot.nv}); joints must match one to one"
        )
    return MjIndexMap(
        robot.floating_base,
        robot.nq,
        robot.nv,
        m.nq,
        m.nv,
        free_q,
        free_v,
        root_body,
        np.array(qadr, dtype=int),
        np.array(vadr, dtype=int),
        np.asarray(pq, dtype=int),
        np.asarray(pv, dtype=int),
        np.flatnonzero(robot.continuous),
    )


def quat_xyzw_to_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """Rotation matrix of a unit quaternion given as (x, y, z, w) (Pinocchio order)."""
    return pin.Quaternion(w, x, y, z).toRotationMatrix()


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b of two 3-vectors (MuJoCo's ``mju_cross``: np.cross costs ~10x more here)."""
    out = np.empty(3)
    mujoco.mju_cross(
        out, np.ascontiguousarray(a, dtype=float), np.ascontiguousarray(b, dtype=float)
    )
    return out


def pin_to_mj_state(
    imap: MjIndexMap, q: np.ndarray, v: np.ndarray, qpos_template: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(qpos, qvel) of MuJoCo from Pinocchio (q, v) (see the module table).

    MuJoCo coordinates that Pinocchio does not have (none for models built by
    :func:`build_mjmodel`) are taken from ``qpos_template`` (zero velocity).
    """
    qpos = np.zeros(imap.nq_mj) if qpos_template is None else np.array(qpos_template, dtype=float)
    qvel = np.zeros(imap.nv_mj)
    if imap.floating_base:
        a, b = imap.free_qpos_adr, imap.free_dof_adr
        qpos[a : a + 3] = q[0:3]
        qpos[a + 3] = q[6]  # w
        qpos[a + 4 : a + 7] = q[3:6]  # x, y, z
        quat = qpos[a + 3 : a + 7].copy()
        quat /= math.sqrt(float(quat @ quat))
        lin = np.empty(3)
        mujoco.mju_rotVecQuat(lin, np.ascontiguousarray(v[0:3], dtype=float), quat)  # R v_lin
        qvel[b : b + 3] = lin
        qvel[b + 3 : b + 6] = v[3:6]
    qpos[imap.qpos_adr] = q[imap.pin_q_idx]
    if imap.cont.size:  # continuous joints: (cos, sin) -> angle
        c = imap.pin_q_idx[imap.cont]
        qpos[imap.qpos_adr[imap.cont]] = np.arctan2(q[c + 1], q[c])
    qvel[imap.dof_adr] = v[imap.pin_v_idx]
    return qpos, qvel


def _conj_unit(quat_wxyz: np.ndarray) -> np.ndarray:
    """Conjugate of the normalized quaternion (w, x, y, z): the inverse rotation."""
    out = np.empty(4)
    mujoco.mju_negQuat(out, np.ascontiguousarray(quat_wxyz, dtype=float))
    mujoco.mju_normalize4(out)
    return out


def mj_to_pin_state(
    imap: MjIndexMap, qpos: np.ndarray, qvel: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Pinocchio (q, v) from MuJoCo (qpos, qvel) (inverse of :func:`pin_to_mj_state`)."""
    q = np.empty(imap.nq)
    v = np.empty(imap.nv)
    if imap.floating_base:
        a, b = imap.free_qpos_adr, imap.free_dof_adr
        q[0:3] = qpos[a : a + 3]
        q[3:6] = qpos[a + 4 : a + 7]  # x, y, z
        q[6] = qpos[a + 3]  # w
        lin = np.empty(3)
        mujoco.mju_rotVecQuat(
            lin, qvel[b : b + 3].copy(), _conj_unit(qpos[a + 3 : a + 7])
        )  # R^T pdot
        v[0:3] = lin
        v[3:6] = qvel[b + 3 : b + 6]
    q[imap.pin_q_idx] = qpos[imap.qpos_adr]
    if imap.cont.size:  # continuous joints: angle -> (cos, sin)
        c, a = imap.pin_q_idx[imap.cont], qpos[imap.qpos_adr[imap.cont]]
        q[c], q[c + 1] = np.cos(a), np.sin(a)
    v[imap.pin_v_idx] = qvel[imap.dof_adr]
    return q, v


def mj_to_pin_acceleration(
    imap: MjIndexMap, qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray
) -> np.ndarray:
    """Pinocchio qdd from MuJoCo qacc at (qpos, qvel): qdd = X^-1 (qacc - Xdot v), i.e.
    base linear part R^T qacc[0:3] - omega x v_lin (module doc)."""
    a = np.empty(imap.nv)
    if imap.floating_base:
        qa, b = imap.free_qpos_adr, imap.free_dof_adr
        conj = _conj_unit(qpos[qa + 3 : qa + 7])
        vl = np.empty(3)
        mujoco.mju_rotVecQuat(vl, qvel[b : b + 3].copy(), conj)
        al = np.empty(3)
        mujoco.mju_rotVecQuat(al, qacc[b : b + 3].copy(), conj)
        a[0:3] = al - cross3(qvel[b + 3 : b + 6], vl)
        a[3:6] = qacc[b + 3 : b + 6]
    a[imap.pin_v_idx] = qacc[imap.dof_adr]
    return a


def velocity_transform(
    imap: MjIndexMap, q: np.ndarray, v: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(X, Xdot v) with v_mj = X v_pin (MuJoCo dof order rows, Pinocchio order columns)."""
    X = np.zeros((imap.nv_mj, imap.nv))
    xdv = np.zeros(imap.nv_mj)
    if imap.floating_base:
        b = imap.free_dof_adr
        R = quat_xyzw_to_matrix(*q[3:7])
        X[b : b + 3, 0:3] = R
        X[b + 3 : b + 6, 3:6] = np.eye(3)
        xdv[b : b + 3] = R @ cross3(v[3:6], v[0:3])
    X[imap.dof_adr, imap.pin_v_idx] = 1.0
    return X, xdv


def pin_dynamics_from_mj(
    m: mujoco.MjModel, d: mujoco.MjData, imap: MjIndexMap, q: np.ndarray, v: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """MuJoCo's mass matrix and bias forces at Pinocchio (q, v), in Pinocchio's convention:
    ``M_pin = X^T M_mj X``, ``nle_pin = X^T (qfrc_bias + M_mj Xdot v)`` (module doc)."""
    d.qpos[:], d.qvel[:] = pin_to_mj_state(imap, q, v, m.qpos0)
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    X, xdv = velocity_transform(imap, q, v)
    return X.T @ M @ X, X.T @ (d.qfrc_bias + M @ xdv)


def frame_in_body(
    m: mujoco.MjModel, imap: MjIndexMap, robot: RobotModel, frame: str, body: int
) -> tuple[np.ndarray, np.ndarray]:
    """Placement (position [m], rotation matrix) of Pinocchio frame ``frame`` in the frame of
    MuJoCo body ``body``: both forward kinematics compared at ``robot.q_reference``."""
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = pin_to_mj_state(imap, robot.q_reference, np.zeros(robot.nv), m.qpos0)
    mujoco.mj_kinematics(m, d)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q_reference)
    oMf = data.oMf[robot.frame_id(frame)]
    Rb = d.xmat[body].reshape(3, 3)
    return Rb.T @ (oMf.translation - d.xpos[body]), Rb.T @ oMf.rotation


__all__ = [
    "frame_in_body",
    "MjIndexMap",
    "index_map",
    "pin_to_mj_state",
    "mj_to_pin_state",
    "mj_to_pin_acceleration",
    "velocity_transform",
    "pin_dynamics_from_mj",
    "quat_xyzw_to_matrix",
]
