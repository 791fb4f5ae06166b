"""MuJoCo backend: the plant built from the URDF is Pinocchio's multibody, and the state,
velocity, acceleration, torque and wrench conventions are mapped exactly.

Free joint (see mptc.sim.mujoco_sim): v_mj = X v_pin with X = blockdiag(R, I, I), hence
M_pin = X^T M_mj X and nle_pin = X^T (qfrc_bias + M_mj Xdot v) with Xdot v = [R (w x v_lin); 0].
Tolerances: ID_RTOL (1e-8, conftest) for identities that hold up to round-off.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from conftest import ID_RTOL, assert_rel_close
from mptc import robots
from mptc.errors import ConfigurationError, ModelError, StateError, UnknownFrameError
from mptc.model import LWA, RobotModel
from mptc.sim.events import ExternalWrench, TorqueOffset, active
from mptc.sim.mujoco_build import TALOS_SOLE_BOX, build_mjmodel
from mptc.sim.mujoco_convert import (
    mj_to_pin_state,
    pin_dynamics_from_mj,
    pin_to_mj_state,
    velocity_transform,
)
from mptc.sim.mujoco_sim import MujocoSimulator

G = 9.81


@pytest.fixture(scope="module")
def talos() -> RobotModel:
    return robots.load("talos")


@pytest.fixture(scope="module")
def talos_built(talos):
    return build_mjmodel(talos)


def _air_state(robot: RobotModel, rng: np.random.Generator, v_scale: float = 1.0):
    """Random (q, v) within the joint limits, a random base orientation, base 5 m up."""
    lo = np.asarray(robot.model.lowerPositionLimit, float).copy()
    hi = np.asarray(robot.model.upperPositionLimit, float).copy()
    if robot.floating_base:
        lo[:3], hi[:3] = (-1.0, -1.0, 5.0), (1.0, 1.0, 6.0)
        lo[3:7], hi[3:7] = -1.0, 1.0
    q = lo + (hi - lo) * rng.uniform(size=robot.nq)
    if robot.floating_base:
        q[3:7] = rng.standard_normal(4)
        q[3:7] /= np.linalg.norm(q[3:7])
    # keep a margin to the joint limits so that no limit constraint is active
    n0 = 7 if robot.floating_base else 0
    mid, half = 0.5 * (lo[n0:] + hi[n0:]), 0.5 * (hi[n0:] - lo[n0:])
    q[n0:] = mid + 0.9 * (q[n0:] - mid).clip(-half, half)
    return q, v_scale * rng.standard_normal(robot.nv)


def _pin_M_nle(robot: RobotModel, q, v):
    data = robot.model.createData()
    M = pin.crba(robot.model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    return M, pin.nonLinearEffects(robot.model, data, q, v)


# ------------------------------------------------------------------ dynamics equal Pinocchio
@pytest.mark.parametrize("name", ["talos", "talos_legs", "talos_left_leg", "panda"])
def test_mass_matrix_and_bias_forces_equal_pinocchio(name, rng):
    robot = robots.load(name)
    m, info = build_mjmodel(robot)
    assert m.nv == robot.nv and m.nu == robot.n_act
    assert abs(info.mass_mujoco - robot.mass) < 1e-9 * robot.mass
    sim_imap = MujocoSimulator(robot, model=m, info=info).imap
    d = mujoco.MjData(m)
    for _ in range(4):
        q, v = _air_state(robot, rng, v_scale=2.0)
        M_mj, nle_mj = pin_dynamics_from_mj(m, d, sim_imap, q, v)
        M, nle = _pin_M_nle(robot, q, v)
        assert_rel_close(M_mj, M, ID_RTOL, what=f"{name} M")
        assert_rel_close(nle_mj, nle, ID_RTOL, what=f"{name} nle")
        if robot.floating_base:  # the Xdot v term is needed: without it the bias differs
            X, _ = velocity_transform(sim_imap, q, v)
            assert np.abs(X.T @ d.qfrc_bias - nle).max() > 1e-3 * np.abs(nle).max()


def test_mass_scale_matches_scaled_pinocchio_model(talos, talos_built, rng):
    """mass_scale = RobotModel.scaled(mass_scale). (An inertia_scale != mass_scale scales each
    URDF link's rotational inertia, while RobotModel.scaled scales Pinocchio's per-joint
    composite inertia, which holds the parallel-axis terms of fixed links: not the same.)"""
    m0 = talos_built[0]
    m1, _ = build_mjmodel(talos, inertia_scale=0.9)
    assert np.allclose(m1.body_mass, m0.body_mass, rtol=1e-15)
    assert np.allclose(m1.body_inertia, 0.9 * m0.body_inertia, rtol=1e-12)
    m, info = build_mjmodel(talos, mass_scale=1.2)
    scaled = talos.scaled(1.2)
    imap = MujocoSimulator(talos, model=m, info=info).imap
    q, v = _air_state(talos, rng)
    M_mj, nle_mj = pin_dynamics_from_mj(m, mujoco.MjData(m), imap, q, v)
    M, nle = _pin_M_nle(scaled, q, v)
    assert_rel_close(M_mj, M, ID_RTOL, what="scaled M")
    assert_rel_close(nle_mj, nle, ID_RTOL, what="scaled nle")


def test_user_mjcf_robot_matches_pinocchio(tmp_path, rng):
    f = tmp_path / "arm2.xml"
    f.write_text("""<mujoco model="arm2"><worldbody>
      <body name="link1"><joint name="j1" type="hinge" axis="0 1 0"/>
        <geom type="capsule" fromto="0 0 0 0.5 0 0" size="0.04" mass="2"/>
        <body name="link2" pos="0.5 0 0"><joint name="j2" type="hinge" axis="0 0.6 0.8"/>
          <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.03" mass="1"/></body></body>
      </worldbody></mujoco>""")
    robot = robots.load(str(f))
    for scale in (1.0, 1.3):  # inertia from the MJCF geoms, then scaled
        m, info = build_mjmodel(robot, floor=False, mass_scale=scale)
        plant = robot.scaled(scale)
        imap = MujocoSimulator(robot, model=m, info=info).imap
        for _ in range(3):
            q, v = rng.uniform(-2, 2, 2), rng.standard_normal(2)
            M_mj, nle_mj = pin_dynamics_from_mj(m, mujoco.MjData(m), imap, q, v)
            M, nle = _pin_M_nle(plant, q, v)
            assert_rel_close(M_mj, M, ID_RTOL, what="mjcf M")
            assert_rel_close(nle_mj, nle, ID_RTOL, what="mjcf nle")


def test_no_joint_damping_friction_or_armature(talos_built):
    m, _ = talos_built  # the URDF has damping 1 / friction 1 on the arms: must be gone
    assert not m.dof_damping.any() and not m.dof_frictionloss.any() and not m.dof_armature.any()
    assert not m.jnt_stiffness.any()


# ------------------------------------------------------------------ state conventions
def test_state_round_trip_is_identity(talos, talos_built, rng):
    sim = MujocoSimulator(talos, model=talos_built[0], info=talos_built[1])
    for _ in range(3):
        q, v = _air_state(talos, rng)
        qpos, qvel = pin_to_mj_state(sim.imap, q, v)
        assert np.allclose(qpos[3:7], [q[6], q[3], q[4], q[5]], atol=0)  # w, x, y, z
        q2, v2 = mj_to_pin_state(sim.imap, qpos, qvel)
        assert_rel_close(q2, q, 1e-14, what="q round trip")
        assert_rel_close(v2, v, 1e-14, what="v round trip")
        sim.reset(q, v)
        q3, v3 = sim.state()
        assert_rel_close(q3, q, 1e-14, what="reset/state q")
        assert_rel_close(v3, v, 1e-14, what="reset/state v")
        # joints are matched by name, not by position
        for _i, n in enumerate(talos.joint_names):
            j = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_JOINT, n)
            assert sim.data.qpos[sim.model.jnt_qposadr[j]] == q[talos.joint_q_index(n)]
            assert sim.data.qvel[sim.model.jnt_dofadr[j]] == v[talos.joint_v_index(n)]


def test_free_joint_velocity_convention_against_mj_integratePos(talos, talos_built, rng):
    """MuJoCo integrates qpos with (world linear, local angular) velocity; mapped back it moves
    as Pinocchio's integrate(q, h v) to first order in h."""
    m, info = talos_built
    imap = MujocoSimulator(talos, model=m, info=info).imap
    h = 1e-7
    for _ in range(3):
        q, v = _air_state(talos, rng)
        qpos, qvel = pin_to_mj_state(imap, q, v)
        mujoco.mj_integratePos(m, qpos, qvel, h)
        q_mj, _ = mj_to_pin_state(imap, qpos, np.zeros(m.nv))
        q_pin = pin.integrate(talos.model, q, h * v)
        dq = pin.difference(talos.model, q_pin, q_mj) / h
        assert np.abs(dq).max() < 1e-5 * max(1.0, np.abs(v).max())
        # and the naive guess (Pinocchio's local linear velocity passed as is) is wrong
        qpos2, qvel2 = pin_to_mj_state(imap, q, v)
        qvel2[0:3] = v[0:3]
        mujoco.mj_integratePos(m, qpos2, qvel2, h)
        q_bad, _ = mj_to_pin_state(imap, qpos2, np.zeros(m.nv))
        assert np.abs(pin.difference(talos.model, q_pin, q_bad) / h).max() > 1e-2


def test_acceleration_equals_aba_with_torques_offsets_and_wrenches(talos, talos_built, rng):
    """In the air: qdd from MuJoCo (mapped) = pin.aba(q, v, tau + offset + J^T w)."""
    sim = MujocoSimulator(talos, model=talos_built[0], info=talos_built[1])
    data = talos.model.createData()
    body, frame = "leg_left_4_link", "leg_right_sole_fix_joint"  # a body and a non-body frame
    assert mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_BODY, frame) < 0
    for k in range(3):
        q, v = _air_state(talos, rng, v_scale=0.5)
        tau = 0.5 * talos.effort_limit * rng.uniform(-1, 1, talos.n_act)
        off = rng.standard_normal(talos.n_act)
        w1, w2 = 20 * rng.standard_normal(6), 20 * rng.standard_normal(6)
        sim.clear_wrenches()
        sim.clear_torque_offset()
        sim.reset(q, v)
        gen = np.concatenate([np.zeros(6), tau])
        if k > 0:
            sim.add_torque_offset(off)
            gen[6:] += off
            sim.apply_wrench(body, w1)
            sim.apply_wrench(frame, w2, point=np.array([0.01, 0.0, 0.0]))
            pin.computeJointJacobians(talos.model, data, q)
            pin.updateFramePlacements(talos.model, data)
            J1 = pin.getFrameJacobian(talos.model, data, talos.frame_id(body), LWA)
            # the point 1 cm along the frame's x axis: shift the LWA Jacobian to it
            fid = talos.frame_id(frame)
            J2 = pin.getFrameJacobian(talos.model, data, fid, LWA).copy()
            r = data.oMf[fid].rotation @ np.array([0.01, 0.0, 0.0])
            J2[:3] -= pin.skew(r) @ J2[3:]
            gen += J1.T @ w1 + J2.T @ w2
        sim.step(tau)
        qdd = pin.aba(talos.model, data, q, v, gen)
        assert_rel_close(sim.acceleration(), qdd, ID_RTOL, what=f"qdd case {k}")
        # the whole generalized force of the step (nv, Pinocchio convention), wrenches included
        assert_rel_close(sim.applied_torque(), gen, ID_RTOL, what=f"applied case {k}")


@pytest.mark.parametrize("integrator", ["implicitfast", "rk4"])
def test_acceleration_is_that_of_the_start_state_for_each_integrator(talos, rng, integrator):
    q, v = _air_state(talos, rng, v_scale=0.3)
    tau = 0.3 * talos.effort_limit * rng.uniform(-1, 1, talos.n_act)
    sim = MujocoSimulator(talos, integrator=integrator, n_substeps=2, collision_meshes=False)
    sim.reset(q, v)
    sim.step(tau)
    qdd = pin.aba(talos.model, talos.model.createData(), q, v, np.r_[np.zeros(6), tau])
    assert_rel_close(sim.acceleration(), qdd, ID_RTOL, what=integrator)


def test_windowed_events_act_only_inside_their_window(talos, talos_built, rng):
    sim = MujocoSimulator(talos, model=talos_built[0], info=talos_built[1])
    q, _ = _air_state(talos, rng)  # away from the joint limits (no limit constraint)
    off = np.zeros(talos.n_act)
    off[talos.joint_names.index("arm_left_4_joint")] = 5.0
    events = [
        TorqueOffset("tau", 0.002, 0.004, off),
        ExternalWrench("push", 0.002, 0.004, "torso_2_link", np.array([50.0, 0, 0, 0, 0, 0])),
    ]
    sim.perturb(events)
    sim.reset(q, np.zeros(talos.nv))
    data = talos.model.createData()
    n_active = 0
    for k in range(6):
        qk, vk = sim.state()
        t = sim.time
        sim.step(np.zeros(talos.n_act))
        gen = np.zeros(talos.nv)
        if active(events[0], t):
            n_active += 1
            gen[6:] += off
            pin.computeJointJacobians(talos.model, data, qk)
            J = pin.getFrameJacobian(talos.model, data, talos.frame_id("torso_2_link"), LWA)
            gen += J.T @ np.array([50.0, 0, 0, 0, 0, 0])
        assert_rel_close(
            sim.acceleration(), pin.aba(talos.model, data, qk, vk, gen), ID_RTOL, what=f"step {k}"
        )
    assert n_active == 2


# ------------------------------------------------------------------ standing on the floor
def _pd_gains(robot: RobotModel, kp: float = 1000.0, w_max: float = 50.0):
    """Kp on the legs and torso; on the light arm/head/gripper joints min(Kp, M_ii w_max^2), so
    that a 1 kHz zero-order-hold PD stays stable (Kd dt / M_ii < 1), Kd = 2 sqrt(Kp M_ii)."""
    Mref = np.diag(pin.crba(robot.model, robot.model.createData(), robot.q_reference))[6:]
    KP = np.full(robot.n_act, kp)
    KD = np.full(robot.n_act, 2 * np.sqrt(kp))
    for i, n in enumerate(robot.joint_names):
        if not n.startswith(("leg_", "torso_")):
            KP[i] = min(kp, Mref[i] * w_max**2)
            KD[i] = 2 * np.sqrt(KP[i] * Mref[i])
    return KP, KD


def test_talos_stands_on_its_soles_with_joint_pd(talos, talos_built):
    m, info = talos_built
    sim = MujocoSimulator(talos, model=m, info=info)
    q0 = talos.q_reference.copy()
    data = talos.model.createData()
    pin.framesForwardKinematics(talos.model, data, q0)
    for f in ("left_sole_link", "right_sole_link"):  # half_sitting puts the soles on z = 0
        assert abs(data.oMf[talos.frame_id(f)].translation[2]) < 1e-4
    sim.reset(q0, np.zeros(talos.nv))
    KP, KD = _pd_gains(talos)
    qi, vi = talos.joint_indices(talos.joint_names)
    weight = talos.mass * G
    fz = []
    for k in range(1000):
        q, v = sim.state()
        g_act = pin.computeGeneralizedGravity(talos.model, data, q)[6:]
        sim.step(g_act + KP * (q0[qi] - q[qi]) - KD * v[vi])
        assert abs(q[2] - q0[2]) < 0.05, f"base height {q[2]:.3f} m at t = {sim.time:.3f} s"
        if k >= 500:
            w = sim.contact_wrenches()
            fz.append(w["left_sole_link"][2] + w["right_sole_link"][2])
            if k % 100 == 0:
                assert sim.touching_floor() == {"left_sole_link", "right_sole_link"}
    assert abs(np.mean(fz) - weight) < 0.1 * weight
    assert np.all(np.abs(np.array(fz) - weight) < 0.1 * weight)
    # the sole wrenches agree with MuJoCo's own external forces on the sole bodies
    mujoco.mj_rnePostConstraint(m, sim.data)
    wrenches = sim.contact_wrenches()
    for f, bid in info.sole_bodies.items():
        torque_c, force = sim.data.cfrc_ext[bid, :3], sim.data.cfrc_ext[bid, 3:]
        c = sim.data.subtree_com[m.body_rootid[bid]]
        o = sim.data.site_xpos[info.sole_sites[f]]
        expected = np.concatenate([force, torque_c + np.cross(c - o, force)])
        assert_rel_close(wrenches[f], expected, 1e-9, what=f"{f} wrench")
        # a standing foot: normal force up, CoP inside the sole box
        cop = o[:2] + np.array([-wrenches[f][4], wrenches[f][3]]) / wrenches[f][2]
        assert wrenches[f][2] > 0.2 * weight
        R = sim.data.xmat[bid].reshape(3, 3)
        local = R.T @ np.concatenate([cop - o[:2], [0.0]])
        lx, ly, _, ox, oy = info.sole_boxes[f]
        assert abs(local[0] - ox) <= lx / 2 + 1e-6 and abs(local[1] - oy) <= ly / 2 + 1e-6


def test_a_fall_is_detected_by_touching_floor(talos, talos_built):
    sim = MujocoSimulator(talos, model=talos_built[0], info=talos_built[1])
    q = talos.q_reference.copy()
    q[2] = 0.25  # lying on its back: base 25 cm up, pitched by -90 deg
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(0.0, -np.pi / 2, 0.0)).coeffs()
    sim.reset(q, np.zeros(talos.nv))
    for _ in range(300):
        sim.step(np.zeros(talos.n_act))
    touching = sim.touching_floor()
    assert touching - {"left_sole_link", "right_sole_link"}, touching


def test_divergence_shows_as_nan_not_as_a_silent_reset(talos, talos_built, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo appends its warning to ./MUJOCO_LOG.TXT
    sim = MujocoSimulator(talos, model=talos_built[0], info=talos_built[1])
    q = talos.q_reference.copy()
    q[2] += 2.0
    sim.reset(q, np.full(talos.nv, 1e160))  # finite, but v^2 overflows
    sim.step(np.zeros(talos.n_act))
    assert sim.diverged_at == 0.0
    assert not np.isfinite(sim.acceleration()).all()
    sim.reset(q, np.zeros(talos.nv))
    assert sim.diverged_at is None


# ------------------------------------------------------------------ typed errors
def test_build_errors_are_typed(talos):
    with pytest.raises(UnknownFrameError, match="right_sole_link"):
        build_mjmodel(talos, sole_boxes={"left_foot": TALOS_SOLE_BOX})
    assert issubclass(UnknownFrameError, ModelError)
    with pytest.raises(ConfigurationError, match="length_x"):
        build_mjmodel(talos, sole_boxes={"left_sole_link": (0.0, 0.13, 0.02)})
    with pytest.raises(ConfigurationError, match="thickness_z"):
        build_mjmodel(talos, sole_boxes={"left_sole_link": (0.2, 0.13, -0.01)})
    with pytest.raises(ConfigurationError, match="length_x, width_y"):
        build_mjmodel(talos, sole_boxes={"left_sole_link": (0.2, 0.13)})
    for mu in (0.0, -0.5, float("nan")):
        with pytest.raises(ConfigurationError, match="friction"):
            build_mjmodel(talos, friction=mu)
    with pytest.raises(ConfigurationError, match="integrator"):
        build_mjmodel(talos, integrator="leapfrog")
    with pytest.raises(ConfigurationError, match="ground_stiffness"):
        build_mjmodel(talos, ground_stiffness=-1.0)
    bad = RobotModel(talos.model, name="nosource", q_reference=talos.q_reference, source="")
    with pytest.raises(ModelError, match="source"):
        build_mjmodel(bad)


def test_simulator_errors_are_typed(talos, talos_built):
    sim = MujocoSimulator(talos, model=talos_built[0], info=talos_built[1])
    with pytest.raises(StateError, match="size 32"):
        sim.step(np.zeros(5))
    with pytest.raises(StateError, match="NaN"):
        sim.step(np.full(talos.n_act, np.nan))
    with pytest.raises(StateError):
        sim.reset(np.zeros(3), np.zeros(talos.nv))
    with pytest.raises(UnknownFrameError, match="left_sole_link"):
        sim.contact_wrenches(["left_foot"])
    with pytest.raises(UnknownFrameError):
        sim.apply_wrench("no_such_link", np.zeros(6))
    with pytest.raises(ConfigurationError, match="timestep"):
        MujocoSimulator(talos, dt=1e-3, n_substeps=2, model=talos_built[0], info=talos_built[1])


def test_package_paths_resolve_through_package_dirs_and_ros2_prefixes(tmp_path, monkeypatch):
    """package://<pkg>/... meshes: through RobotModel.package_dirs (from_urdf's package_dirs)
    and through AMENT_PREFIX_PATH's <prefix>/share (ROS 2), not dropped."""
    from mptc.sim.mujoco_source import _urdf_text

    mesh = tmp_path / "pkgs" / "my_robot" / "meshes" / "box.stl"
    mesh.parent.mkdir(parents=True)
    mesh.write_bytes(b"solid x\nendsolid x\n")
    urdf = tmp_path / "r.urdf"
    urdf.write_text(
        '<robot name="r"><link name="a"/><link name="b"><inertial><mass value="1"/>'
        '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>'
        '<collision><geometry><mesh filename="package://my_robot/meshes/box.stl"/></geometry>'
        '</collision></link><joint name="j" type="revolute"><parent link="a"/>'
        '<child link="b"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="5" '
        'velocity="1"/></joint></robot>'
    )
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    robot = RobotModel.from_urdf(str(urdf), package_dirs=[str(tmp_path / "pkgs")])
    assert robot.package_dirs == [str(tmp_path / "pkgs")] == robot.copy().package_dirs
    text, dropped = _urdf_text(urdf, True, robot.package_dirs)
    assert not dropped and str(mesh) in text
    share = tmp_path / "install" / "share" / "my_robot" / "meshes"
    share.mkdir(parents=True)
    (share / "box.stl").write_bytes(mesh.read_bytes())
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path / "install"))
    text, dropped = _urdf_text(urdf, True, [])
    assert not dropped and str(share / "box.stl") in text


def test_a_robot_without_joints_is_a_model_error(tmp_path):
    urdf = tmp_path / "rigid.urdf"
    urdf.write_text('<robot name="rigid"><link name="a"/></robot>')
    with pytest.raises(ModelError, match="no joints"):
        RobotModel.from_urdf(str(urdf))
