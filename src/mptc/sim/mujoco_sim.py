"""Simulator 2: MuJoCo contact simulation with Pinocchio's state conventions.

The plant is built by :func:`mptc.sim.mujoco_build.build_mjmodel` from the robot's own
URDF/MJCF file; :class:`MujocoSimulator` speaks the controller's language only:

State conventions (all conversion happens in :func:`pin_to_mj_state`, :func:`mj_to_pin_state`
and :func:`mj_to_pin_acceleration`, on a joint index map built **by name**, :class:`MjIndexMap`)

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

Control: :meth:`MujocoSimulator.step` holds the actuated joint torques (``robot.joint_names``
order, clamped by MuJoCo to +-effort limit) for one control period ``dt`` made of
``n_substeps`` MuJoCo steps of ``dt / n_substeps``.

Forces reported after a step (contact wrenches, ``touching_floor``) are those MuJoCo computed
at the start of the last MuJoCo step (with RK4: at its last stage), whereas :meth:`acceleration`
is the acceleration at the state the controller saw, i.e. at the start of the *first* MuJoCo
step of the period (what the Lyapunov monitor needs, as with the Pinocchio simulator).

Perturbations: :meth:`add_torque_offset` (joint torque offset, a generalized force not clamped
by the motor limits), :meth:`apply_wrench` (world-aligned wrench at a body-fixed point, through
``xfrc_applied``), both persistent until cleared, and the windowed events of
:mod:`mptc.sim.events` through :meth:`set_perturbations`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from mptc.errors import (
    ConfigurationError,
    ModelError,
    UnknownFrameError,
    check_finite_vector,
)
from mptc.model import RobotModel
from mptc.sim.events import ExternalWrench, TorqueOffset, active
from mptc.sim.mujoco_build import FREE_JOINT_NAME, MjBuildInfo, build_mjmodel, mj_body_name


# ---------------------------------------------------------------------------- conversion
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

    @property
    def v_perm(self) -> np.ndarray:
        """MuJoCo dof index of every Pinocchio velocity coordinate (base first)."""
        out = np.empty(self.nv, dtype=int)
        if self.floating_base:
            out[:6] = self.free_dof_adr + np.arange(6)
        out[self.pin_v_idx] = self.dof_adr
        return out


def _index_map(m: mujoco.MjModel, robot: RobotModel) -> MjIndexMap:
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
    )


def quat_xyzw_to_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """Rotation matrix of a unit quaternion given as (x, y, z, w) (Pinocchio order)."""
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz, wx, wy, wz = x * y, x * z, y * z, w * x, w * y, w * z
    return np.array(
        [
            [1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy)],
            [2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx)],
            [2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy)],
        ]
    )


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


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
    qvel[imap.dof_adr] = v[imap.pin_v_idx]
    return qpos, qvel


def _conj_unit(quat_wxyz: np.ndarray) -> np.ndarray:
    """Conjugate of the normalized quaternion (w, x, y, z): the inverse rotation."""
    w, x, y, z = quat_wxyz.tolist()
    s = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
    return np.array((w * s, -x * s, -y * s, -z * s))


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
        w0, w1, w2 = qvel[b + 3 : b + 6].tolist()
        v0, v1, v2 = vl.tolist()
        a[0] = al[0] - (w1 * v2 - w2 * v1)
        a[1] = al[1] - (w2 * v0 - w0 * v2)
        a[2] = al[2] - (w0 * v1 - w1 * v0)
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
        xdv[b : b + 3] = R @ _cross(v[3:6], v[0:3])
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


# ---------------------------------------------------------------------------- simulator
class MujocoSimulator:
    """MuJoCo plant of ``robot`` with Pinocchio-convention state, torques and accelerations.

    Parameters
    ----------
    robot: the controller's :class:`RobotModel` (its ``source`` URDF/MJCF builds the plant).
    dt: control period [s] (one :meth:`step`); n_substeps: MuJoCo steps per control period
        (MuJoCo timestep = dt / n_substeps).
    model, info: a prebuilt ``(MjModel, MjBuildInfo)`` from :func:`build_mjmodel` (its
        timestep must equal dt / n_substeps); otherwise ``build_options`` go to
        :func:`build_mjmodel` (``sole_boxes``, ``friction``, ``ground_solref``,
        ``mass_scale``, ``integrator`` ...).
    """

    def __init__(
        self,
        robot: RobotModel,
        dt: float = 1e-3,
        n_substeps: int = 1,
        *,
        model: mujoco.MjModel | None = None,
        info: MjBuildInfo | None = None,
        **build_options,
    ) -> None:
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise ConfigurationError(f"MujocoSimulator: dt must be > 0 s, got {dt!r}")
        if not (isinstance(n_substeps, (int, np.integer)) and n_substeps >= 1):
            raise ConfigurationError(
                f"MujocoSimulator: n_substeps must be an integer >= 1, got {n_substeps!r}"
            )
        self.robot = robot
        self.dt = float(dt)
        self.n_substeps = int(n_substeps)
        timestep = self.dt / self.n_substeps
        if model is None:
            if "timestep" in build_options:
                raise ConfigurationError("MujocoSimulator: give dt and n_substeps, not timestep")
            model, info = build_mjmodel(robot, timestep=timestep, **build_options)
        else:
            if build_options:
                raise ConfigurationError(
                    f"MujocoSimulator: build options {sorted(build_options)} need model=None"
                )
            if info is None:
                raise ConfigurationError(
                    "MujocoSimulator: a prebuilt model needs its MjBuildInfo (info=)"
                )
            if abs(model.opt.timestep - timestep) > 1e-12 * max(1.0, timestep):
                raise ConfigurationError(
                    f"MujocoSimulator: model timestep {model.opt.timestep} s != "
                    f"dt / n_substeps = {timestep} s"
                )
        self.model: mujoco.MjModel = model
        self.info: MjBuildInfo = info
        self.data = mujoco.MjData(model)
        self.imap = _index_map(model, robot)
        self.n_act = robot.n_act
        self._act = np.asarray(info.actuator_ids, dtype=int)
        self._act_is_range = bool(np.array_equal(self._act, np.arange(model.nu)))
        self._floor = info.floor_geom
        self._sole_index = {f: i for i, f in enumerate(info.sole_frames)}
        self._geom_sole = np.full(model.ngeom, -1, dtype=int)
        for f, g in info.sole_geoms.items():
            self._geom_sole[g] = self._sole_index[f]
        self._sole_site_ids = np.array([info.sole_sites[f] for f in info.sole_frames], dtype=int)
        self._geom_sole_list = self._geom_sole.tolist()
        self._buf6 = np.zeros(6)
        self._rk4 = int(model.opt.integrator) == int(mujoco.mjtIntegrator.mjINT_RK4)
        self._geom_body_name = [
            mj_body_name(model, model.geom_bodyid[g]) for g in range(model.ngeom)
        ]
        # persistent perturbations set by the user
        self._tau_offset = np.zeros(self.n_act)
        self._wrenches: dict[tuple[int, tuple[float, ...]], tuple[np.ndarray, np.ndarray]] = {}
        self._anchors: dict[str, tuple[int, tuple[np.ndarray, np.ndarray]]] = {}
        # windowed perturbations (mptc.sim.events)
        self.perturbations: list[TorqueOffset | ExternalWrench] = []
        self._qdd: np.ndarray | None = np.zeros(robot.nv)
        self._acc_state: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.reset(robot.q_reference, np.zeros(robot.nv))

    # ------------------------------------------------------------------ state
    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return float(self.data.time)

    def reset(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> None:
        """Set the state from Pinocchio (q, v) at time ``t`` [s]; controls set to zero.

        User wrenches and torque offsets persist (clear them explicitly)."""
        q, v = self.robot.check_state(q, v)
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[:], d.qvel[:] = pin_to_mj_state(self.imap, q, v, m.qpos0)
        d.time = float(t)
        self._xfrc_dirty = False  # mj_resetData zeroed xfrc_applied
        self.diverged_at = None
        mujoco.mj_forward(m, d)
        self._qdd = mj_to_pin_acceleration(self.imap, d.qpos, d.qvel, d.qacc)
        self._acc_state = None

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """Current (q, v) in Pinocchio's convention (new arrays)."""
        return mj_to_pin_state(self.imap, self.data.qpos, self.data.qvel)

    def acceleration(self) -> np.ndarray:
        """qdd [Pinocchio convention] at the state the last :meth:`step` started from, under the
        torques it applied (incl. contact and limit forces): what ``state()`` was before the step
        plus the applied torques produced. After :meth:`reset`: at zero control."""
        if self._qdd is None:  # mapped on demand: step() only keeps the MuJoCo arrays
            assert self._acc_state is not None
            self._qdd = mj_to_pin_acceleration(self.imap, *self._acc_state)
        return self._qdd.copy()

    # ------------------------------------------------------------------ perturbations
    def set_perturbations(self, events: list[TorqueOffset | ExternalWrench]) -> None:
        """Windowed perturbations (active on [start, end) of simulated time), as the Pinocchio
        simulator: TorqueOffset (n_act) on the actuated joints, ExternalWrench at a frame."""
        for e in events:
            if isinstance(e, ExternalWrench):
                self._anchor(e.frame)
                check_finite_vector("wrench", e.wrench, 6, f"perturbation {e.name!r}")
            elif isinstance(e, TorqueOffset):
                check_finite_vector("tau", e.tau, self.n_act, f"perturbation {e.name!r}")
            else:
                raise ConfigurationError(
                    f"perturbation {e!r} is neither a TorqueOffset nor an ExternalWrench"
                )
        self.perturbations = list(events)

    def add_torque_offset(self, tau: np.ndarray) -> None:
        """Add a joint torque offset tau_int [Nm] (n_act, ``robot.joint_names`` order), applied
        as a generalized force (not clamped by the motor limits) until cleared."""
        check_finite_vector("tau", tau, self.n_act, "MujocoSimulator.add_torque_offset")
        self._tau_offset = self._tau_offset + np.asarray(tau, float)

    def clear_torque_offset(self) -> None:
        self._tau_offset = np.zeros(self.n_act)

    def apply_wrench(
        self, name: str, wrench_world: np.ndarray, point: np.ndarray | None = None
    ) -> None:
        """Apply a wrench [f (N); torque (Nm)] in world axes at a point of body or frame ``name``
        (``point``: offset [m] in that frame's axes, default its origin), from now until
        :meth:`clear_wrenches`. The point moves with the body; the wrench stays world-aligned.
        Wrenches on the same point add up."""
        check_finite_vector("wrench_world", wrench_world, 6, "MujocoSimulator.apply_wrench")
        body, (p, R) = self._anchor(name)
        off = np.zeros(3) if point is None else np.asarray(point, float)
        check_finite_vector("point", off, 3, "MujocoSimulator.apply_wrench")
        local = p + R @ off
        key = (body, tuple(local.tolist()))
        w = np.asarray(wrench_world, float)
        prev = self._wrenches.get(key)
        self._wrenches[key] = (local, w.copy() if prev is None else prev[1] + w)

    def clear_wrenches(self) -> None:
        """Remove every wrench of :meth:`apply_wrench`."""
        self._wrenches.clear()
        self.data.xfrc_applied[:] = 0.0

    def _anchor(self, name: str) -> tuple[int, tuple[np.ndarray, np.ndarray]]:
        """(MuJoCo body id, (origin, axes) of ``name`` in that body's frame)."""
        hit = self._anchors.get(name)
        if hit is not None:
            return hit
        m = self.model
        bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
        if bid >= 0:
            hit = (bid, (np.zeros(3), np.eye(3)))
        else:
            if name not in self.robot.frame_names:
                bodies = [mj_body_name(m, i) for i in range(1, m.nbody)]
                raise UnknownFrameError(
                    name, set(bodies) | set(self.robot.frame_names), what="body or frame"
                )
            hit = self._frame_anchor(name)
        self._anchors[name] = hit
        return hit

    def _frame_anchor(self, name: str) -> tuple[int, tuple[np.ndarray, np.ndarray]]:
        robot, m = self.robot, self.model
        fr = robot.model.frames[robot.frame_id(name)]
        jid = fr.parentJoint
        if jid == 0:
            bid = 0
        elif robot.floating_base and jid == 1:
            bid = self.imap.root_body
        else:
            j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, robot.model.names[jid])
            if j < 0:
                raise ModelError(
                    f"frame {name!r}: its joint {robot.model.names[jid]!r} is not in the "
                    "MuJoCo model"
                )
            bid = int(m.jnt_bodyid[j])
        # placement of the frame in the body: compare both kinematics at the reference posture
        d = mujoco.MjData(m)
        d.qpos[:], d.qvel[:] = pin_to_mj_state(
            self.imap, robot.q_reference, np.zeros(robot.nv), m.qpos0
        )
        mujoco.mj_kinematics(m, d)
        data = robot.model.createData()
        pin.framesForwardKinematics(robot.model, data, robot.q_reference)
        oMf = data.oMf[robot.frame_id(name)]
        Rb = d.xmat[bid].reshape(3, 3)
        return bid, (Rb.T @ (oMf.translation - d.xpos[bid]), Rb.T @ oMf.rotation)

    def _set_wrenches(self, t: float) -> None:
        """Fill xfrc_applied (world force and torque at each body's centre of mass)."""
        d = self.data
        windowed = [e for e in self.perturbations if isinstance(e, ExternalWrench) and active(e, t)]
        if not self._wrenches and not windowed:
            if self._xfrc_dirty:
                d.xfrc_applied[:] = 0.0
                self._xfrc_dirty = False
            return
        mujoco.mj_kinematics(self.model, d)  # current body poses
        d.xfrc_applied[:] = 0.0
        items = list(self._wrenches.items())
        for e in windowed:
            body, (p, _) = self._anchor(e.frame)
            items.append(((body, ()), (p, np.asarray(e.wrench, float))))
        for (body, _), (local, w) in items:
            R = d.xmat[body].reshape(3, 3)
            p_world = d.xpos[body] + R @ local
            f = w[:3]
            d.xfrc_applied[body, :3] += f
            d.xfrc_applied[body, 3:] += w[3:] + _cross(p_world - d.xipos[body], f)
        self._xfrc_dirty = True

    _xfrc_dirty = False

    # ------------------------------------------------------------------ stepping
    def step(self, tau_act: np.ndarray) -> None:
        """Advance one control period with the actuated joint torques ``tau_act`` [Nm]
        (``robot.joint_names`` order) held constant (MuJoCo clamps them to +-effort limit)."""
        tau = (
            tau_act
            if (type(tau_act) is np.ndarray and tau_act.dtype == np.float64)
            else np.asarray(tau_act, dtype=float)
        )
        if tau.shape != (self.n_act,) or not math.isfinite(float(tau.sum())):
            # raises StateError on a wrong size or NaN/inf entries (huge finite values pass:
            # MuJoCo clamps them to the motor limits)
            check_finite_vector("tau_act", tau, self.n_act, "MujocoSimulator.step")
        m, d, imap = self.model, self.data, self.imap
        if self._act_is_range:
            d.ctrl[:] = tau
        else:
            d.ctrl[self._act] = tau
        t = float(d.time)
        offset = self._tau_offset
        windowed = [
            e.tau for e in self.perturbations if isinstance(e, TorqueOffset) and active(e, t)
        ]
        if windowed:
            offset = offset + np.sum(windowed, axis=0)
        d.qfrc_applied[imap.dof_adr] = offset
        if self._wrenches or self.perturbations or self._xfrc_dirty:
            self._set_wrenches(t)
        qpos0 = d.qpos.copy()
        qvel0 = d.qvel.copy()
        if self._rk4:
            # mj_step = forward + RK4, but leaves the last stage's qacc: keep the first one
            mujoco.mj_forward(m, d)
            qacc0 = d.qacc.copy()
            mujoco.mj_RungeKutta(m, d, 4)
        else:
            mujoco.mj_step(m, d)  # Euler/implicit: d.qacc is the start state's acceleration
            qacc0 = d.qacc.copy()
        self._acc_state = (qpos0, qvel0, qacc0)
        self._qdd = None
        for _ in range(self.n_substeps - 1):
            if self._xfrc_dirty:
                self._set_wrenches(float(d.time))
            mujoco.mj_step(m, d)
        if self.diverged_at is None and not (
            math.isfinite(float(d.qpos.sum())) and math.isfinite(float(d.qvel.sum()))
        ):
            self.diverged_at = t  # MuJoCo's auto-reset is off: NaN stays visible

    diverged_at: float | None = None
    """Start time [s] of the first step after which the state was NaN/inf (None: never).
    The state and :meth:`acceleration` are then NaN, as with the Pinocchio simulator."""

    def applied_torque(self) -> np.ndarray:
        """Joint torques [Nm] that acted in the last MuJoCo step (after the motor clamp), plus
        the torque offsets, in ``robot.joint_names`` order."""
        d = self.data
        return d.actuator_force[self._act] + d.qfrc_applied[self.imap.dof_adr]

    # ------------------------------------------------------------------ contacts
    def contact_wrenches(self, frames: list[str] | None = None) -> dict[str, np.ndarray]:
        """Ground wrench on each sole: {frame: [f (N); torque (Nm)]} in world axes at the sole
        frame origin, summed over the contacts of the frame's sole box (zero when in the air)."""
        info = self.info
        frames = info.sole_frames if frames is None else list(frames)
        for f in frames:
            if f not in info.sole_geoms:
                raise UnknownFrameError(f, info.sole_frames, what="sole frame with a contact box")
        total = self._sole_wrench_array()
        return {f: total[self._sole_index[f]].copy() for f in frames}

    def _sole_wrench_array(self) -> np.ndarray:
        """(n_soles, 6) wrenches in ``info.sole_frames`` order (see :meth:`contact_wrenches`).

        Plain Python floats: with at most a few contacts per foot this is several times
        faster than small-array numpy."""
        n_soles = len(self.info.sole_frames)
        d = self.data
        ncon = d.ncon
        if ncon == 0 or n_soles == 0:
            return np.zeros((n_soles, 6))
        c = d.contact
        geom_sole = self._geom_sole_list
        g1 = c.geom1[:ncon].tolist()
        g2 = c.geom2[:ncon].tolist()
        acc = [[0.0] * 6 for _ in range(n_soles)]
        frames: list = []
        pos: list = []
        sites: list = []
        m, buf = self.model, self._buf6
        for i in range(ncon):
            s = geom_sole[g2[i]]
            sign = 1.0  # the force of geom1 on geom2 is +F in the contact frame
            if s < 0:
                s = geom_sole[g1[i]]
                sign = -1.0
                if s < 0:
                    continue
            if not frames:
                frames = c.frame[:ncon].tolist()
                pos = c.pos[:ncon].tolist()
                sites = d.site_xpos[self._sole_site_ids].tolist()
            mujoco.mj_contactForce(m, d, i, buf)
            f0, f1, f2, t0, t1, t2 = buf.tolist()
            n0, n1, n2, a0, a1, a2, b0, b1, b2 = frames[i]  # rows: normal, tangent 1, tangent 2
            fx = sign * (f0 * n0 + f1 * a0 + f2 * b0)
            fy = sign * (f0 * n1 + f1 * a1 + f2 * b1)
            fz = sign * (f0 * n2 + f1 * a2 + f2 * b2)
            tx = sign * (t0 * n0 + t1 * a0 + t2 * b0)
            ty = sign * (t0 * n1 + t1 * a1 + t2 * b1)
            tz = sign * (t0 * n2 + t1 * a2 + t2 * b2)
            p, o = pos[i], sites[s]
            rx, ry, rz = p[0] - o[0], p[1] - o[1], p[2] - o[2]
            w = acc[s]
            w[0] += fx
            w[1] += fy
            w[2] += fz
            w[3] += tx + ry * fz - rz * fy
            w[4] += ty + rz * fx - rx * fz
            w[5] += tz + rx * fy - ry * fx
        return np.array(acc)

    def touching_floor(self) -> set[str]:
        """Names of the MuJoCo bodies (URDF links) in contact with the floor."""
        d = self.data
        floor = self._floor
        ncon = d.ncon
        if floor is None or ncon == 0:
            return set()
        names = self._geom_body_name
        out: set[str] = set()
        c = d.contact
        for a, b in zip(c.geom1[:ncon].tolist(), c.geom2[:ncon].tolist(), strict=True):
            if a == floor:
                out.add(names[b])
            elif b == floor:
                out.add(names[a])
        return out

    # ------------------------------------------------------------------ checks
    def pinocchio_dynamics(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo's (M, nle) at (q, v) in Pinocchio's convention, on a scratch MjData."""
        return pin_dynamics_from_mj(self.model, mujoco.MjData(self.model), self.imap, q, v)


__all__ = [
    "MujocoSimulator",
    "MjIndexMap",
    "pin_to_mj_state",
    "mj_to_pin_state",
    "mj_to_pin_acceleration",
    "velocity_transform",
    "pin_dynamics_from_mj",
    "quat_xyzw_to_matrix",
    "FREE_JOINT_NAME",
]
