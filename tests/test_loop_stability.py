"""The closed loop linearised (mptc.loop_stability): the mathematics and the verdict of
`mptc check` against what the simulator does."""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pytest

from mptc import gains, loop_stability, robots
from mptc.cli import main
from mptc.run import run
from mptc.scenarios import loader
from test_gains import _posture_only

ROOT = robots.robots_dir()
PENDULUM = str(ROOT / "double_pendulum_description/urdf/double_pendulum.urdf")


def _hold(tmp_path: Path, D: float, integrator: str = "rk4", v0=(0.0, 0.0)) -> str:
    """The double pendulum held at a bent posture by one joint task (all joints, K = 30)."""
    return _posture_only(tmp_path, D, K=30.0, v0=v0, integrator=integrator)


def _built(path: str):
    return loader.build(*loader.load(path))


@pytest.mark.parametrize("integrator", ["rk4", "semi_implicit_euler"])
@pytest.mark.parametrize("D", [0.05, 0.3])
def test_at_rest_the_linearised_loop_is_the_integrator_map_of_the_task_error_dynamics(
    tmp_path, integrator: str, D: float
) -> None:
    """At rest at the reference, one joint task covering all joints and the plant equal to
    the model: the loop's Jacobian is the integrator's one-step map of (E) with Li = M^-1
    (gains.STEP_MAPS), so their eigenvalues agree (to the finite differences' error)."""
    built = _built(_hold(tmp_path, D, integrator))
    A = loop_stability.linearise(built, built.q0, built.v0)
    built.model.update(built.q0, built.v0)
    Li = built.model.terms.Minv
    K = np.eye(2) * 30.0
    step = gains.STEP_MAPS[integrator](gains.error_dynamics(Li @ K, Li @ (D * np.eye(2))), 1e-3)
    # the loop's state is (dq, v); (E)'s is (x_err, xd_err) = -(dq, v): the same map
    np.testing.assert_allclose(A, step, rtol=0, atol=1e-6 * np.abs(step).max())
    z_loop = np.sort(np.abs(np.linalg.eigvals(A)))
    z_task = np.sort(np.abs(np.linalg.eigvals(step)))
    np.testing.assert_allclose(z_loop, z_task, rtol=1e-6, atol=1e-9)


def _limit_damping(tmp_path: Path) -> float:
    """The posture damping at the RK4 limit of the per-task estimate (D scales its step)."""
    (rep,) = gains.scenario_stability(_built(_hold(tmp_path, 1.0, v0=(0.1, -0.1))))
    return 1.0 / rep.step_fraction


@pytest.mark.parametrize("factor", [0.9, 1.15])
def test_the_verdict_predicts_whether_the_run_diverges(tmp_path, factor: float) -> None:
    """Just inside the sampled loop's limit the loop is stable and the run holds; just beyond
    it the loop is unstable (confirmed on the loop itself), the run warns at its start and
    diverges."""
    D = factor * _limit_damping(tmp_path)
    path = _hold(tmp_path, D, v0=(0.1, -0.1))
    verdict = loop_stability.loop_stability(_built(path))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = run(path, progress=False, plots=False)
    warned = any(issubclass(w.category, gains.StabilityWarning) for w in caught)
    assert verdict.unstable is (factor > 1.0)
    assert warned is verdict.unstable
    assert res.metrics["diverged"] is verdict.unstable
    if verdict.unstable and verdict.note is None:
        assert verdict.growth_rate > loop_stability.UNSTABLE_RATE
        assert verdict.confirmed_growth is not None and verdict.confirmed_growth > 1.0


def test_linearising_leaves_the_run_as_it_was(tmp_path) -> None:
    """The check's ticks change neither the solver's counters nor the simulator's state, and
    the run after it is the run without it (bit for bit)."""
    path = _hold(tmp_path, 0.3, v0=(0.1, -0.1))
    a, b = _built(path), _built(path)
    counters = dict(vars(a.controller.solver))
    loop_stability.loop_stability(a)
    for k, v in counters.items():
        now = vars(a.controller.solver)[k]
        assert np.array_equal(now, v) if isinstance(v, np.ndarray) else now == v, k
    q, v = a.simulator.state()
    np.testing.assert_array_equal(q, a.q0)
    np.testing.assert_array_equal(v, a.v0)
    from mptc.run.loop import simulate

    la, lb = simulate(a, progress=False), simulate(b, progress=False)
    np.testing.assert_array_equal(la["tau_cmd"], lb["tau_cmd"])


@pytest.mark.parametrize("name", ["g1-stand", "romeo-stand"])
def test_humanoids_that_stand_pass_check_strict(name: str, capsys) -> None:
    """g1-stand and romeo-stand stand (tests/test_floating_scenarios.py); the per-task
    estimate flags their feet, the closed loop is stable: `mptc check --strict` passes."""
    assert main(["check", name, "--strict"]) == 0
    out = capsys.readouterr().out
    assert "StabilityWarning" not in out
    assert "closed loop linearised at t = 0.3 s" in out and ": stable" in out


def test_a_loop_beyond_its_limit_fails_check_strict(capsys) -> None:
    """g1-stand with every foot and posture damping ten times larger whips its light joints
    beyond their velocity limits within the settling time: unstable, exit 1 with --strict."""
    sets = []
    sc, _ = loader.load("g1-stand")
    for i, t in enumerate(sc.tasks):
        if getattr(t, "D", None) is not None and t.type in ("joint", "foot", "cartesian"):
            D = np.asarray(t.D, float) * 10.0
            sets += ["--set", f"tasks.{i}.D={D.tolist() if D.ndim else float(D)}"]
    assert main(["check", "g1-stand", "--strict", *sets]) == 1
    out = capsys.readouterr().out
    assert "StabilityWarning: the sampled closed loop is unstable" in out


def test_the_solver_state_is_kept_in_one_place(tmp_path, monkeypatch) -> None:
    """One check snapshots the controller's solver state once (not once more inside its
    linearisation), and still leaves its counters as they were."""
    calls = []
    snapshot = loop_stability._solver_state

    def counted(controller):
        calls.append(controller)
        return snapshot(controller)

    monkeypatch.setattr(loop_stability, "_solver_state", counted)
    built = _built(_hold(tmp_path, 0.3, v0=(0.1, -0.1)))
    counters = dict(vars(built.controller.solver))
    loop_stability.loop_stability(built)
    assert len(calls) == 1
    for k, v in counters.items():
        now = vars(built.controller.solver)[k]
        assert np.array_equal(now, v) if isinstance(v, np.ndarray) else now == v, k


def test_settling_is_the_runs_nominal_loop() -> None:
    """Settling resets the simulator once and then steps it as `mptc run` does: on MuJoCo
    (whose reset clears its solver's warm start) its state is the run's, bit for bit."""
    from mptc.run.loop import simulate

    sc, path = loader.load("g1-stand")
    a, b = loader.build(sc, path), loader.build(sc, path)
    resets = []
    reset = a.simulator.reset

    def counted(*args, **kwargs):
        resets.append(args)
        reset(*args, **kwargs)

    a.simulator.reset = counted
    q, v, t = loop_stability.settle(a, 0.05)
    assert len(resets) == 1
    b = dataclasses.replace(b, settings=dataclasses.replace(b.settings, duration=t))
    log = simulate(b, progress=False)
    assert log["t"][-1] == pytest.approx(t, abs=1e-12)
    np.testing.assert_array_equal(log["q"][-1], q)
    np.testing.assert_array_equal(log["v"][-1], v)


# ----------------------------------------------------------------------------- single support
#: talos-walk with a rotational damping of the left sole's task far beyond the light foot's
#: sampled limit: a contact holds that foot in double support (stable there), not while it
#: swings over the first step (0.5-1.3 s): the run vibrates and falls
SWING_DAMPED = "tasks.5.D=[300, 300, 300, 100, 100, 100]"


def test_single_support_phase_of_a_walk() -> None:
    built = loader.build(*loader.load("talos-walk"))
    phase = loop_stability.single_support_phase(built)
    assert phase is not None
    assert (phase.t, phase.duration) == pytest.approx((0.9, 0.8))
    assert (phase.stance, phase.swing, phase.swing_tasks) == (
        "right_sole_link",
        "left_sole_link",
        ("left_foot",),
    )
    assert phase.threshold == pytest.approx(np.log(loop_stability.SINGLE_SUPPORT_GROWTH) / 0.8)
    assert loop_stability.single_support_phase(_built_named("talos-stand")) is None
    short = _built_named("talos-walk", ["duration=0.6"])  # ends before the first step's middle
    assert loop_stability.single_support_phase(short) is None


def _built_named(name: str, sets: list[str] | None = None):
    return loader.build(*loader.load(name, sets))


def test_check_sees_a_walk_that_is_unstable_in_single_support_only(capsys) -> None:
    """`mptc check` linearised only the initial double support, where a contact holds both
    feet: it passed this walk, which falls during its first step. Now the loop is also
    linearised in the middle of the first single support, with the swing foot's own
    per-task estimate as the cause."""
    assert main(["check", "talos-walk", "--strict", "--set", SWING_DAMPED]) == 1
    out = capsys.readouterr().out
    double, single = (ln for ln in out.splitlines() if "closed loop" in ln and "Warning" not in ln)
    assert double.strip().startswith("closed loop linearised at t = 0.3 s") and "stable" in double
    assert "in single support (stance right_sole_link, swing left_sole_link)" in single
    assert "UNSTABLE" in single
    (warning,) = [ln for ln in out.splitlines() if ln.startswith("StabilityWarning")]
    assert "in single support" in warning and "task 'left_foot'" in warning
    m = run("talos-walk", progress=False, plots=False, overrides=["duration=1.6", SWING_DAMPED])
    assert m.metrics["fell"] is True  # the outcome the verdict predicts


@pytest.mark.parametrize("name", ["talos-walk", "g1-walk"])
def test_builtin_walks_are_stable_in_single_support(name: str, capsys) -> None:
    assert main(["check", name, "--strict"]) == 0
    (single,) = [ln for ln in capsys.readouterr().out.splitlines() if "in single support" in ln]
    assert single.endswith(": stable")
