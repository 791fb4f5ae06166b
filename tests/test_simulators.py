"""The Simulator protocol (mptc.sim.base): both simulators implement it, share one size contract
for perturbations (TorqueOffset: n_act entries) and apply the same generalized torque for the
same command and perturbations; one closed loop (mptc.run.simulate) runs both."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from conftest import ID_RTOL, assert_rel_close
from mptc import robots
from mptc.errors import ConfigurationError, StateError, UnknownFrameError
from mptc.model import LWA
from mptc.run import simulate
from mptc.run.recorders import (
    CartesianRecorder,
    ContactRecorder,
    JointRecorder,
    StateRecorder,
    recorders_for,
)
from mptc.scenarios import loader
from mptc.sim.base import ContactSimulator, Simulator, StageController, StepClock
from mptc.sim.events import ExternalWrench, TorqueOffset
from mptc.sim.mujoco_sim import MujocoSimulator
from mptc.sim.pinocchio_sim import PinocchioSimulator

LEG = "talos_left_leg"
FRAME = "left_sole_link"


@pytest.fixture(scope="module")
def leg_sims():
    """The same fixed-base robot in both simulators (MuJoCo without joint limits, so that only
    the commanded and perturbing forces act)."""
    robot = robots.load(LEG)
    pin_sim = PinocchioSimulator(robots.load(LEG), dt=1e-3)
    mj_sim = MujocoSimulator(robot, dt=1e-3, joint_limits=False, collision_meshes=False)
    return robot, pin_sim, mj_sim


def test_both_simulators_implement_the_protocol(leg_sims):
    _, pin_sim, mj_sim = leg_sims
    assert isinstance(pin_sim, Simulator) and isinstance(mj_sim, Simulator)
    assert isinstance(mj_sim, ContactSimulator) and not isinstance(pin_sim, ContactSimulator)
    assert isinstance(pin_sim, StageController) and not isinstance(mj_sim, StageController)


@pytest.mark.parametrize("which", ["pinocchio", "mujoco"])
def test_torque_offset_of_the_wrong_size_is_refused(leg_sims, which):
    robot, pin_sim, mj_sim = leg_sims
    sim = pin_sim if which == "pinocchio" else mj_sim
    bad = TorqueOffset("tau_int", 0.0, 1.0, np.ones(robot.n_act + 1))
    with pytest.raises(ConfigurationError, match=rf"'tau_int'.*{robot.n_act} entries"):
        sim.perturb([bad])
    with pytest.raises(ConfigurationError, match="6 entries"):
        sim.perturb([ExternalWrench("push", 0.0, 1.0, FRAME, np.ones(5))])
    with pytest.raises(UnknownFrameError):
        sim.perturb([ExternalWrench("push", 0.0, 1.0, "no_such_frame", np.ones(6))])
    sim.perturb([])


def test_floating_base_torque_offset_has_no_base_rows():
    """On Talos (nv 38, n_act 32) an nv-sized offset, the old loader's size, is refused."""
    talos = robots.load("talos")
    sim = MujocoSimulator(talos, collision_meshes=False)
    with pytest.raises(ConfigurationError, match="32 entries"):
        sim.perturb([TorqueOffset("tau_int", 0.0, 1.0, np.zeros(talos.nv))])
    sim.perturb([TorqueOffset("tau_int", 0.0, 1.0, np.zeros(talos.n_act))])


def test_same_perturbations_give_the_same_applied_torque_in_both_simulators(leg_sims, rng):
    """tau + tau_int + J^T w (nv) at the start of the step, in both; the same qdd as well."""
    robot, pin_sim, mj_sim = leg_sims
    q = robot.q_reference + 0.1 * rng.standard_normal(robot.nq)
    v = 0.3 * rng.standard_normal(robot.nv)
    tau = 0.2 * robot.effort_limit * rng.uniform(-1, 1, robot.n_act)
    off = 5.0 * rng.standard_normal(robot.n_act)
    w = np.array([30.0, -10.0, 20.0, 1.0, -2.0, 0.5])
    events = [TorqueOffset("tau_int", 0.0, 0.5, off), ExternalWrench("push", 0.0, 0.5, FRAME, w)]
    data = robot.model.createData()
    pin.computeJointJacobians(robot.model, data, q)
    pin.updateFramePlacements(robot.model, data)
    J = pin.getFrameJacobian(robot.model, data, robot.frame_id(FRAME), LWA)
    expected = tau + off + J.T @ w
    for sim in (pin_sim, mj_sim):
        sim.perturb(events)
        sim.reset(q, v)
        sim.step(tau)
        assert_rel_close(sim.applied_torque(), expected, ID_RTOL, what=type(sim).__name__)
    assert_rel_close(mj_sim.acceleration(), pin_sim.acceleration(), ID_RTOL, what="qdd")
    # outside the window only the command acts
    for sim in (pin_sim, mj_sim):
        sim.reset(q, v, t=0.5)
        sim.step(tau)
        assert_rel_close(sim.applied_torque(), tau, ID_RTOL, what=f"{type(sim).__name__} after")
        sim.perturb([])


def test_time_counts_steps_exactly(leg_sims):
    _, pin_sim, mj_sim = leg_sims
    for sim in (pin_sim, mj_sim):
        sim.reset(*sim.state(), t=0.25)
        for _ in range(7):
            sim.step(np.zeros(6))
        assert sim.time == 257 * 1e-3
    clock = StepClock(1e-3)
    clock.reset(1.0)
    for _ in range(2000):
        clock.tick()
    assert clock.time == 3000 * 1e-3  # summing dt would miss by round-off


def test_pinocchio_rk4_stage_controller(leg_sims, rng):
    """Without a controller tau_act is held over the RK4 stages; a constant controller gives
    the same step, a state-dependent one a different one."""
    robot, _, _ = leg_sims
    tau = rng.uniform(-5, 5, robot.n_act)
    runs = {}
    for name, fn in (
        ("hold", None),
        ("constant", lambda q, v, t: tau),
        ("damping", lambda q, v, t: tau - 10.0 * v),
    ):
        sim = PinocchioSimulator(robots.load(LEG), controller=fn)
        sim.reset(robot.q_reference, np.ones(robot.nv))
        sim.step(tau)
        runs[name] = np.concatenate(sim.state())
    assert np.array_equal(runs["hold"], runs["constant"])
    assert np.abs(runs["hold"] - runs["damping"]).max() > 1e-6
    with pytest.raises(StateError):
        sim.step(np.zeros(robot.n_act + 1))


def _short(name: str, extra: list[str] | None = None) -> loader.Built:
    scenario, file = loader.load(name, ["duration=0.02", *(extra or [])])
    return loader.build(scenario, file)


def test_one_loop_runs_both_simulators():
    pin_run, mj_run = _short("fixed-base-regulation"), _short("talos-stand")
    assert isinstance(pin_run.simulator, PinocchioSimulator)
    assert isinstance(mj_run.simulator, MujocoSimulator)
    kinds = [[type(r) for r in recorders_for(b)] for b in (pin_run, mj_run)]
    # talos-stand has Cartesian tasks (torso, feet): their targets and poses are logged
    assert kinds == [
        [StateRecorder, JointRecorder],
        [StateRecorder, CartesianRecorder, ContactRecorder],
    ]
    logs = [simulate(b, progress=False) for b in (pin_run, mj_run)]
    for b, log in zip((pin_run, mj_run), logs, strict=True):
        assert len(log["t"]) == 21 and not np.isfinite(log["diverged_at_s"])
        assert log["tau_cmd"].shape == (21, b.model.n_act)
        assert np.isfinite(log["Vdot"]).all()
    assert {"tau_applied", "joint_ref"} <= set(logs[0]) and "wrench_meas" not in logs[0]
    assert {"wrench_meas", "com", "qp_ok"} <= set(logs[1]) and "tau_applied" not in logs[1]


def test_torque_offset_event_of_a_floating_scenario_acts_in_mujoco():
    """A scenario's torque_offset (n_act entries) on Talos reaches MuJoCo's joints."""
    talos = robots.load("talos")
    tau = [0.0] * talos.n_act
    tau[talos.joint_names.index("arm_left_4_joint")] = 7.0
    event = f"events=[{{type: torque_offset, name: tau_int, start: 0.0, end: 1.0, tau: {tau}}}]"
    built = _short("talos-stand", [event])
    (ev,) = built.schedule.events
    assert isinstance(ev, TorqueOffset) and ev.tau.shape == (talos.n_act,)
    simulate(built, progress=False)
    sim = built.simulator
    motors = np.zeros(talos.nv)
    motors[6:] = sim.data.actuator_force[sim.info.actuator_ids]
    assert_rel_close(sim.applied_torque()[6:] - motors[6:], np.array(tau), 1e-9, what="offset")


ARM = """<mujoco model="arm2"><worldbody><body name="link1">
<joint name="j1" type="hinge" axis="0 1 0"/><geom type="capsule" fromto="0 0 0 0.5 0 0" size="0.04" mass="2"/>
<body name="link2" pos="0.5 0 0"><joint name="j2" type="hinge" axis="0 1 0"/>
<geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.03" mass="1"/></body></body></worldbody></mujoco>
"""


@pytest.mark.parametrize("simulator", ["pinocchio", "mujoco"])
def test_a_two_joint_user_robot_runs_in_both_simulators(tmp_path, simulator):
    """nq = 2 (no base height to check for falls); a fixed-base robot in MuJoCo without
    contacts runs the pseudo-inverse controller through the same loop."""
    (tmp_path / "arm2.xml").write_text(ARM)
    (tmp_path / "arm.yaml").write_text(
        f"""name: arm
robot: {tmp_path / "arm2.xml"}
duration: 0.1
initial_state: {{q: [0.3, -0.2]}}
simulator: {{type: {simulator}, dt: 0.001}}
tasks:
  - {{name: joints, type: joint, joints: [j1, j2], K: 50, D: 5,
      reference: {{type: constant, value: [0.0, 0.0]}}}}
events:
  - {{type: torque_offset, name: tau_int, start: 0.02, end: 0.05, tau: [1.0, -1.0]}}
"""
    )
    scenario, file = loader.load(str(tmp_path / "arm.yaml"))
    log = simulate(loader.build(scenario, file), progress=False)
    assert len(log["t"]) == 101 and not np.isfinite(log["diverged_at_s"])
    assert np.abs(log["q"][-1]).max() < 0.3  # moving to the setpoint
