"""Limits (issue 11, item 3): effort limits in every solve and as actuator saturation, joint
position and velocity limits as viability-based acceleration bounds (Del Prete, RA-L 2018),
and the limit metrics of every run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mptc import robots
from mptc.run import run
from mptc.scenarios import loader
from mptc.sim.pinocchio_sim import PinocchioSimulator
from mptc.solvers import JointLimits
from mptc.solvers.limits import acceleration_bounds

#: a Cartesian target far outside the Panda's reach: the arm stretches into its joint limits
REACH = """
name: panda-reach-out
robot: panda
duration: 2.0
weighting: pwow
initial_state: {q: reference}
simulator: {type: pinocchio, dt: 0.001, integrator: rk4}
tasks:
  - name: hand
    type: cartesian
    frame: panda_hand
    axes: [x, y, z]
    K: 400
    D: 40
    position: {type: constant, value: [1.4, 0.6, 0.3]}
  - name: posture
    type: joint
    joints: all
    K: 2
    D: 2
    weight: 0.1
    reference: {type: constant, value: reference}
"""


def test_bounds_are_viable_under_the_greedy_acceleration() -> None:
    """Accelerating at the upper bound every step, then as hard as allowed: never past the
    position or velocity limit (the state stays viable: it can always stop in time)."""
    rng = np.random.default_rng(0)
    n, dt = 200, 1e-3
    q_min, q_max = np.full(n, -1.0), np.full(n, 1.0)
    v_max, a_max = np.full(n, 3.0), rng.uniform(5.0, 50.0, n)
    q, v = rng.uniform(-0.9, 0.9, n), rng.uniform(-2.0, 2.0, n)
    for _ in range(3000):
        lo, hi = acceleration_bounds(q, v, q_min, q_max, v_max, a_max, dt)
        assert (lo <= hi + 1e-9).all()
        a = np.minimum(hi, 1e4)  # pushed towards the upper limit as hard as allowed
        q, v = q + dt * v + 0.5 * dt * dt * a, v + dt * a
        assert (q <= q_max + 1e-9).all() and (np.abs(v) <= v_max + 1e-9).all()
    assert q.max() > 0.99  # it did reach the limit


def test_violated_agrees_with_the_bounds() -> None:
    model = robots.load("panda")
    jl = JointLimits(model, 1e-3)
    rng = np.random.default_rng(1)
    for _ in range(500):
        q = model.integrate_joints(model.q_reference, rng.uniform(-2, 2, 7))
        v, a = rng.normal(0, 2, 7), rng.normal(0, 2000, 7)
        lo, hi = jl.bounds(q, v)
        inside = bool(((a >= lo - 1e-9) & (a <= hi + 1e-9)).all())
        assert jl.violated(a, q, v) is not inside


def test_default_max_acceleration_comes_from_the_effort_limits() -> None:
    model = robots.load("panda")
    jl = JointLimits(model, 1e-3)
    assert jl.n_rows == 7 and (jl.a_max > 0).all() and np.isfinite(jl.a_max).all()
    assert JointLimits(model, 1e-3, 10.0).a_max.tolist() == [10.0] * 7


def test_pinocchio_simulator_saturates_at_the_effort_limits() -> None:
    model = robots.load("panda")
    sim = PinocchioSimulator(model.copy())
    tau = np.full(7, 500.0)
    sim.step(tau)
    np.testing.assert_allclose(sim.applied_torque(), model.effort_limit)
    free = PinocchioSimulator(model.copy(), saturate=False)
    free.step(tau)
    np.testing.assert_allclose(free.applied_torque(), tau)


def test_the_main_job_stays_within_its_limits() -> None:
    m = run("fixed-base-conflicting", progress=False).metrics
    assert m["max_torque_over_limit_Nm"] == 0.0
    assert m["torque_saturation_fraction"] == 0.0
    assert m["max_joint_limit_violation_rad"] == 0.0
    assert m["max_velocity_limit_violation_rad_s"] == 0.0
    assert m["limited_solves"] > 0 and m["limit_qp_failures"] == 0


def test_without_torque_limits_the_overshoot_and_saturation_are_reported() -> None:
    m = run(
        "fixed-base-conflicting", progress=False, overrides=["solver.torque_limits=false"]
    ).metrics
    # eq. (36) alone asks 216 Nm of leg_left_3_joint (160 Nm): the simulator clips it
    assert m["max_torque_over_limit_Nm"] > 40.0
    assert 0.0 < m["torque_saturation_fraction"] < 0.1


@pytest.mark.parametrize("solver", ["pinv", "qp"])
def test_reaching_out_stays_inside_the_joint_limits(tmp_path: Path, solver: str) -> None:
    f = tmp_path / "reach.yaml"
    f.write_text(REACH)
    m = run(str(f), progress=False, overrides=[f"solver.type={solver}"]).metrics
    assert m["max_joint_limit_violation_rad"] <= 1e-3
    assert m["max_velocity_limit_violation_rad_s"] <= 1e-3
    assert m["max_torque_over_limit_Nm"] == 0.0
    assert m["joint_limits_relaxed"] == 0 and m["limit_qp_failures"] == 0
    assert not m["diverged"]
    built = loader.build(*loader.load(str(f), [f"solver.type={solver}"]))
    if solver == "qp":
        assert built.controller.solver.joint_limits is not None


def test_reaching_out_without_joint_limits_reports_the_violation(tmp_path: Path) -> None:
    f = tmp_path / "reach.yaml"
    f.write_text(REACH)
    m = run(str(f), progress=False, overrides=["solver.joint_limits=false"]).metrics
    assert m["max_joint_limit_violation_rad"] > 0.1
    assert m["max_velocity_limit_violation_rad_s"] > 0.1


def test_a_joint_without_a_range_gets_no_position_bound() -> None:
    """A URDF revolute joint with lower = upper (no range given) is not held at that value."""
    model = robots.load("panda")
    model.position_lower[0] = model.position_upper[0] = 0.0
    jl = JointLimits(model, 1e-3)
    lo, hi = jl.bounds(model.q_reference, np.zeros(7))
    assert jl.q_min[0] < -1e8 and jl.q_max[0] > 1e8
    assert hi[0] > 1e3 and lo[0] < -1e3  # only the velocity bound (2.175 rad/s / dt) is left


def test_relaxed_solves_are_counted_once_for_either_solver(load_robot):
    """Both solvers count relaxed ticks in ``relaxed`` (PinvSolver.relaxed_ticks is its 0.2
    alias): joint_limits_relaxed reports the count once."""
    from mptc.metrics import solver_limit_counts
    from mptc.solvers import PinvSolver

    solver = PinvSolver(load_robot("talos_left_leg"))
    solver.relaxed, solver.failures = 3, 2
    assert solver.relaxed_ticks == 3
    counts = solver_limit_counts(solver)
    assert counts["joint_limits_relaxed"] == 3 and counts["limit_qp_failures"] == 2
