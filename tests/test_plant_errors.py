"""Plant errors of issue 13 item 1 (simulator.plant / simulator.sensor_noise): each key has
the same effect in the Pinocchio and the MuJoCo simulator, and zero values change nothing."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mptc.errors import ScenarioError, UnknownJointError
from mptc.robots import load
from mptc.run.loop import simulate
from mptc.run.sensing import SensorNoise
from mptc.scenarios import loader
from mptc.scenarios import schema as S
from mptc.sim.actuators import Actuators
from mptc.sim.mujoco_sim import MujocoSimulator
from mptc.sim.pinocchio_sim import PinocchioSimulator
from mptc.sim.plant_errors import LinkError, PlantErrors, joint_vector, link_inertia

DT = 1e-3


@pytest.fixture(scope="module")
def leg():
    return load("talos_left_leg")


def make_sim(kind: str, robot, errors: PlantErrors, n_substeps: int = 1):
    if kind == "pinocchio":
        return PinocchioSimulator(robot.copy(), DT, plant_errors=errors)
    return MujocoSimulator(robot.copy(), DT, n_substeps, plant_errors=errors)


def applied(sim, n_act: int) -> np.ndarray:
    return sim.applied_torque()[-n_act:]


SIMS = ["pinocchio", "mujoco"]


@pytest.mark.parametrize("kind", SIMS)
@pytest.mark.parametrize("delay_periods", [2.0, 1.5, 0.25])
def test_delay_applies_the_command_of_delay_seconds_ago(kind, leg, delay_periods):
    """applied(k) = (1 - f) cmd(k - n) + f cmd(k - n - 1), cmd(<0) = cmd(0)."""
    sim = make_sim(kind, leg, PlantErrors(torque_delay=delay_periods * DT))
    n, f = int(math.floor(delay_periods)), delay_periods - math.floor(delay_periods)
    cmds = [np.full(leg.n_act, 1.0 + k) for k in range(8)]
    for k, c in enumerate(cmds):
        sim.step(c)
        a, b = cmds[max(k - n, 0)], cmds[max(k - n - 1, 0)]
        np.testing.assert_allclose(applied(sim, leg.n_act), (1 - f) * a + f * b, atol=1e-9)


@pytest.mark.parametrize(("kind", "n_substeps"), [("pinocchio", 1), ("mujoco", 1), ("mujoco", 4)])
def test_lag_step_response_reaches_63_percent_at_the_time_constant(kind, n_substeps, leg):
    f_c = 1.0 / (2 * math.pi * 0.02)  # time constant 20 ms = 20 periods
    sim = make_sim(kind, leg, PlantErrors(actuator_bandwidth=f_c), n_substeps)
    sim.step(np.zeros(leg.n_act))
    h = DT / n_substeps
    for k in range(1, 41):
        sim.step(np.ones(leg.n_act))
        # the torque of the first substep of period k: (k - 1) n_substeps + 1 lag substeps
        expected = 1.0 - math.exp(-2 * math.pi * f_c * ((k - 1) * DT + h))
        np.testing.assert_allclose(applied(sim, leg.n_act), expected, rtol=1e-9)
        if n_substeps == 1 and k == 20:
            assert applied(sim, leg.n_act)[0] == pytest.approx(1 - math.exp(-1), rel=1e-12)


def test_lag_discretisation_is_exact_for_the_first_order_ode():
    """After many substeps the lag equals the ODE's solution 1 - exp(-t/T), any h."""
    for ns in (1, 3, 10):
        act = Actuators(DT, ns, bandwidth=5.0)
        act.period(np.zeros(1))
        act.substep()
        act.period(np.ones(1))
        for _ in range(50 * ns):
            tau = act.substep()
        assert tau[0] == pytest.approx(1 - math.exp(-2 * math.pi * 5.0 * 0.05), rel=1e-12)


@pytest.mark.parametrize("kind", SIMS)
def test_torque_offset_on_one_joint_only(kind, leg):
    offset = joint_vector({"leg_left_4_joint": 3.0}, leg.joint_names, "torque_offset")
    sim = make_sim(kind, leg, PlantErrors(torque_offset=offset))
    cmd = np.linspace(-5.0, 5.0, leg.n_act)
    sim.step(cmd)
    expected = cmd.copy()
    expected[leg.joint_names.index("leg_left_4_joint")] += 3.0
    np.testing.assert_allclose(applied(sim, leg.n_act), expected, atol=1e-9)


@pytest.mark.parametrize("kind", SIMS)
def test_per_joint_coulomb_friction_acts_on_its_joint_only(kind, leg):
    """A joint moving fast against 4 Nm of Coulomb friction decelerates by 4 Nm / its inertia
    more than without; the other joints are untouched."""
    j = leg.joint_names.index("leg_left_1_joint")
    v = np.zeros(leg.nv)
    v[j] = 1.0
    qdd = {}
    for c in (0.0, 4.0):
        errors = PlantErrors(
            coulomb_friction=joint_vector({"leg_left_1_joint": c}, leg.joint_names, "c")
        )
        sim = make_sim(kind, leg, errors)
        sim.reset(leg.q_reference, v)
        sim.step(np.zeros(leg.n_act))
        qdd[c] = sim.acceleration()
    M = pin.crba(leg.model, leg.model.createData(), leg.q_reference)
    M = np.triu(M) + np.triu(M, 1).T
    dtau = M @ (qdd[4.0] - qdd[0.0])
    expected = np.zeros(leg.nv)
    expected[j] = -4.0  # tanh(1 / 0.01) = 1 in Pinocchio; MuJoCo's frictionloss at sliding
    np.testing.assert_allclose(dtau, expected, atol=0.05)


def _moving_mass(kind: str, sim) -> float:
    if kind == "pinocchio":
        model = sim.plant.model
        return sum(model.inertias[i].mass for i in range(1, model.njoints))
    return float(sim.model.body_mass[sim.model.body_weldid != 0].sum())


@pytest.mark.parametrize("kind", SIMS)
def test_link_mass_changes_the_plant_only(kind, leg):
    """Plant mass + (scale - 1) m_link; the controller's model keeps the nominal mass."""
    link = "leg_left_4_link"
    _, _, own = link_inertia(leg.model, link)
    assert own.mass > 0.5
    err = LinkError(mass_scale=1.5, com_offset=(0.02, -0.01, 0.03), inertia_scale=2.0)
    controller_mass = leg.mass
    nominal = _moving_mass(kind, make_sim(kind, leg, PlantErrors()))
    changed = _moving_mass(kind, make_sim(kind, leg, PlantErrors(links={link: err})))
    assert changed - nominal == pytest.approx(0.5 * own.mass, rel=1e-9)
    assert leg.mass == controller_mass


def test_link_errors_agree_between_the_simulators(leg):
    """Same link error -> the same mass matrix at the same posture in both plants."""
    errs = {"leg_left_4_link": LinkError(1.3, (0.01, 0.0, -0.02), 1.7)}
    pin_sim = make_sim("pinocchio", leg, PlantErrors(links=errs))
    mj_sim = make_sim("mujoco", leg, PlantErrors(links=errs))
    q = leg.q_reference
    M_pin = pin.crba(pin_sim.plant.model, pin_sim.plant.model.createData(), q)
    M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
    m, d = mj_sim.model, mj_sim.data
    M_mj = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M_mj)
    idx = mj_sim.imap.dof_adr
    np.testing.assert_allclose(M_mj[np.ix_(idx, idx)], M_pin, atol=1e-9)
    nominal = pin.crba(leg.model, leg.model.createData(), q)
    assert np.abs(np.triu(nominal) - np.triu(M_pin)).max() > 1e-3  # the error did act


def test_joint_vector_patterns_and_unknown_names(leg):
    v = joint_vector({"leg_*": 1.0, "leg_left_4_joint": 5.0}, leg.joint_names, "x")
    assert v[leg.joint_names.index("leg_left_4_joint")] == 5.0
    assert (np.delete(v, leg.joint_names.index("leg_left_4_joint")) == 1.0).all()
    with pytest.raises(UnknownJointError, match="leg_left_1_joint"):
        joint_vector({"knee": 1.0}, leg.joint_names, "x")


def test_sensor_noise_has_the_stated_standard_deviations():
    robot = load("talos")
    spec = S.SensorNoiseSpec(
        q=0.01, v=0.1, base_position=0.002, base_orientation=0.02, base_velocity=0.05,
        base_angular_velocity=0.3, seed=4,
    )  # fmt: skip
    noise = SensorNoise(robot, spec)
    q, v = robot.q_reference, np.zeros(robot.nv)
    dq, dv = [], []
    for _ in range(3000):
        noise.sample()
        qs, vs = noise.sensed(q, v)
        dq.append(pin.difference(robot.model, q, qs))
        dv.append(vs - v)
    sq, sv = np.std(dq, axis=0), np.std(dv, axis=0)
    for sl, want in ((slice(0, 3), 0.002), (slice(3, 6), 0.02), (slice(6, None), 0.01)):
        np.testing.assert_allclose(sq[sl], want, rtol=0.08)
    for sl, want in ((slice(0, 3), 0.05), (slice(3, 6), 0.3), (slice(6, None), 0.1)):
        np.testing.assert_allclose(sv[sl], want, rtol=0.08)


def test_sensor_noise_reaches_the_controller_not_the_log():
    base = ["duration=0.02"]
    noisy = [*base, "simulator.sensor_noise={q: 0.002, v: 0.05, seed: 7}"]
    logs = [simulate(loader.build(*loader.load("fixed-base-conflicting", o)), progress=False)
            for o in (base, noisy, noisy)]  # fmt: skip
    np.testing.assert_array_equal(logs[0]["q"][0], logs[1]["q"][0])  # true initial state
    assert not np.array_equal(logs[0]["tau_cmd"][0], logs[1]["tau_cmd"][0])  # sensed one
    np.testing.assert_array_equal(logs[1]["tau_cmd"], logs[2]["tau_cmd"])  # seeded


ZERO_KEYS = [
    "simulator.plant.torque_delay=0.0",
    "simulator.plant.torque_offset={leg_left_4_joint: 0.0}",
    "simulator.plant.coulomb_friction={leg_left_1_joint: 0.0}",
    "simulator.plant.viscous_friction={'leg_*': 0.0}",
    "simulator.plant.links={leg_left_4_link: {mass_scale: 1.0}}",
    "simulator.sensor_noise={q: 0.0, seed: 3}",
]


@pytest.mark.parametrize("scenario", ["fixed-base-conflicting", "talos-stand"])
def test_zero_valued_keys_are_bit_identical_to_absent_keys(scenario):
    base = ["duration=0.03"]
    a = simulate(loader.build(*loader.load(scenario, base)), progress=False)
    b = simulate(loader.build(*loader.load(scenario, base + ZERO_KEYS)), progress=False)
    for k in ("q", "v", "qdd", "tau_cmd", "V"):
        np.testing.assert_array_equal(a[k], b[k])


@pytest.mark.parametrize(
    ("edit", "key", "text"),
    [
        ("simulator.plant.coulomb_friction={leg_left_9_joint: 1}", "coulomb_friction",
         "leg_left_1_joint"),
        ("simulator.plant.viscous_friction={leg_left_1_joint: -1}", "viscous_friction", ""),
        ("simulator.plant.actuator_bandwidth=0", "actuator_bandwidth", ""),
        ("simulator.plant.torque_delay=-0.001", "torque_delay", ""),
        ("simulator.plant.links={no_link: {mass_scale: 2}}", "links", "leg_left_4_link"),
        ("simulator.plant.links={leg_left_4_link: {mass_scale: 0}}", "links", ""),
        ("simulator.sensor_noise={q: -1}", "sensor_noise", ""),
    ],
)  # fmt: skip
def test_bad_plant_error_values_name_the_key(edit, key, text):
    with pytest.raises(ScenarioError) as exc:
        loader.build(*loader.load("fixed-base-conflicting", [edit]))
    assert key in str(exc.value) and text in str(exc.value)


def test_sweep_perturbs_delay_and_a_per_joint_friction(tmp_path):
    """Campaign perturbations address the new keys by dotted path, dict entries included."""
    from mptc.sweep.campaign import load_campaign

    camp = tmp_path / "c.yaml"
    camp.write_text(
        f"name: plant\nscenario: {loader.scenario_path('talos-walk-experiment')}\n"
        "trials: 2\nseed: 3\nperturbations:\n"
        "  simulator.plant.torque_delay: {uniform: [0.0, 0.002]}\n"
        "  simulator.plant.coulomb_friction.leg_left_4_joint: {uniform: [0.0, 3.0]}\n"
    )
    lc = load_campaign(str(camp))
    values = lc.sample(1)
    sc, f = loader.load(lc.scenario_file, lc.overrides(lc.spec.variants[0], values))
    plant = sc.simulator.plant
    assert plant.torque_delay == values["simulator.plant.torque_delay"]
    c = values["simulator.plant.coulomb_friction.leg_left_4_joint"]
    assert isinstance(plant.coulomb_friction, dict)
    assert plant.coulomb_friction["leg_left_4_joint"] == c
    assert plant.coulomb_friction["leg_*"] == 2.0  # the scenario's other entries stay
    sim = loader.build(sc, f).simulator
    j = sim.imap.dof_adr[sim.robot.joint_names.index("leg_left_4_joint")]
    assert sim.model.dof_frictionloss[j] == pytest.approx(c)
    assert sim.actuators.delay == values["simulator.plant.torque_delay"]


def test_logged_tau_applied_is_the_delayed_command():
    """The loop logs what acted: tau_applied(k) = cmd(k - 3) with a 3-period delay (0.5 ms
    periods), clipped at the effort limits; qdd (the Lyapunov analysis' actual rate) is that
    torque's acceleration."""
    sc, f = loader.load(
        "fixed-base-conflicting", ["duration=0.02", "simulator.plant.torque_delay=0.0015"]
    )
    built = loader.build(sc, f)
    log = simulate(built, progress=False)
    cmd, app = log["tau_cmd"], log["tau_applied"]
    lim = built.model.effort_limit
    shifted = np.vstack([cmd[:1], cmd[:1], cmd[:1], cmd[:-3]])
    np.testing.assert_allclose(app, np.clip(shifted, -lim, lim), atol=1e-12)
    plant = built.simulator.plant
    for k in (0, 10, 30):
        qdd = pin.aba(plant.model, plant.model.createData(), log["q"][k], log["v"][k], app[k])
        np.testing.assert_allclose(log["qdd"][k], qdd, atol=1e-9)


def test_random_pushes_are_seeded_poisson_horizontal_pushes():
    from mptc.scenarios.build_events import random_pushes

    spec = S.RandomPushes(frame="base_link", rate=2.0, force=(50.0, 150.0), duration=0.1, seed=5)
    pushes = random_pushes(spec, duration=2000.0)
    again = random_pushes(spec, duration=2000.0)
    assert [p.start for p in pushes] == [p.start for p in again]
    assert len(pushes) == pytest.approx(4000, rel=0.05)  # rate x time
    w = np.array([p.wrench for p in pushes])
    f = np.linalg.norm(w[:, :2], axis=1)
    assert f.min() >= 50.0 and f.max() <= 150.0 and not w[:, 2:].any()
    gaps = np.diff([p.start for p in pushes])
    assert gaps.mean() == pytest.approx(0.5, rel=0.05) and gaps.std() == pytest.approx(0.5, rel=0.1)
    assert all(p.end - p.start == pytest.approx(0.1) for p in pushes)


def test_random_pushes_key_builds_external_wrenches_and_checks_the_frame():
    edit = "random_pushes={frame: base_link, rate: 2.0, force: [10, 20], start: 1.0, seed: 1}"
    built = loader.build(*loader.load("talos-stand", [edit, "duration=5.0"]))
    pushes = [e for e in built.schedule.perturbations() if e.name.startswith("random_push_")]
    assert pushes and all(1.0 <= p.start < 5.0 for p in pushes)
    with pytest.raises(ScenarioError, match="random_pushes.frame"):
        loader.build(*loader.load("talos-stand", [edit.replace("base_link", "nope")]))
    with pytest.raises(ScenarioError, match="random_pushes"):
        loader.load("talos-stand", ["random_pushes={frame: base_link, rate: 1, force: [5, 1]}"])


def test_ground_keys_reach_the_mujoco_floor_and_need_mujoco():
    edits = ["simulator.ground={stiffness: 20000, damping: 400, friction: 0.6}"]
    sim = loader.build(*loader.load("talos-stand", edits)).simulator
    floor = sim.info.floor_geom
    np.testing.assert_allclose(sim.model.geom_solref[floor], [-20000.0, -400.0])
    assert sim.model.geom_friction[floor][0] == pytest.approx(0.6)
    soft = loader.build(*loader.load("talos-stand", ["simulator.ground.timeconst=0.03"]))
    np.testing.assert_allclose(soft.simulator.model.geom_solref[floor], [0.03, 1.0])
    for bad in ("simulator.ground.stiffness=-1", "simulator.ground.friction=0"):
        with pytest.raises(ScenarioError, match="simulator.ground"):
            loader.load("talos-stand", [bad])
    with pytest.raises(ScenarioError, match="simulator.ground.*no floor"):
        loader.load("fixed-base-conflicting", ["simulator.ground.friction=0.5"])


@pytest.mark.parametrize(
    "key",
    [
        "simulator.plant.coulomb_friction.leg_left_9_joint",
        "simulator.plant.links.no_such_link.mass_scale",
    ],
)
def test_campaign_naming_an_unknown_joint_or_link_fails_before_any_trial(tmp_path, key):
    from mptc.sweep.campaign import load_campaign

    camp = tmp_path / "c.yaml"
    camp.write_text(
        f"name: plant\nscenario: {loader.scenario_path('talos-walk-experiment')}\n"
        f"trials: 2\nseed: 3\nperturbations:\n  {key}: {{uniform: [1.0, 2.0]}}\n"
    )
    with pytest.raises(ScenarioError) as exc:
        load_campaign(str(camp))
    assert exc.value.key == f"perturbations.{key}" and str(camp) in str(exc.value)


def test_base_noise_on_a_fixed_base_robot_is_an_error():
    with pytest.raises(ScenarioError, match="sensor_noise.base_velocity"):
        loader.build(*loader.load("fixed-base-conflicting",
                                  ["simulator.sensor_noise={base_velocity: 0.1}"]))  # fmt: skip


def test_noisy_walk_keeps_walking_and_logs_the_true_state():
    """Talos stands under q/v and base noise; its CoM log is the true one (smooth), not the
    sensed one (which jumps by the noise every tick)."""
    noise = ("simulator.sensor_noise={q: 0.0005, v: 0.005, base_position: 0.001, "
             "base_orientation: 0.001, base_velocity: 0.005, base_angular_velocity: 0.005}")  # fmt: skip
    log = simulate(loader.build(*loader.load("talos-stand", ["duration=0.3", noise])),
                   progress=False)  # fmt: skip
    com = log["com"]
    assert np.abs(np.diff(com, axis=0)).max() < 2e-4  # 1 mm base noise would jump more
    assert (log["base_height"] > 0.9).all()


@settings(max_examples=60, deadline=None)
@given(
    periods=st.floats(0.0, 6.0),
    cmds=st.lists(st.floats(-100, 100), min_size=1, max_size=20),
)
def test_delay_is_linear_interpolation_of_the_command_sequence(periods, cmds):
    """u_k = the command sequence (held before its start) linearly interpolated at k - d/dt
    (a delay of up to 6 periods of 0.1 s: within the 1 s cap of torque_delay)."""
    act = Actuators(0.1, 1, delay=periods * 0.1)
    for k, c in enumerate(cmds):
        act.period(np.array([c]))
        u = act.substep()[0]
        want = np.interp(k - periods, np.arange(len(cmds)), cmds)  # np.interp holds the ends
        assert u == pytest.approx(want, abs=1e-9 * (1 + abs(want)))


@given(st.dictionaries(st.sampled_from([f"j{i}" for i in range(6)]), st.floats(-5, 5)))
def test_joint_vector_sets_exactly_the_named_joints(values):
    names = [f"j{i}" for i in range(6)]
    v = joint_vector(values, names, "x")
    for i, n in enumerate(names):
        assert v[i] == values.get(n, 0.0)
