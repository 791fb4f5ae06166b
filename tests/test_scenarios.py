"""Built-in fixed-base scenarios: metrics from the simulation against the paper's claims."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mptc import robots
from mptc.run import run


@pytest.fixture(scope="module")
def regulation():
    return run("fixed-base-regulation", progress=False)


@pytest.fixture(scope="module")
def conflicting_pwow():
    return run("fixed-base-conflicting", weighting="pwow", progress=False)


@pytest.fixture(scope="module")
def conflicting_identity():
    return run("fixed-base-conflicting", weighting="identity", progress=False)


def test_regulation_lyapunov_never_rises_between_events(regulation):
    m = regulation.metrics
    # Vdot = Vdot_des <= 0 outside the torque-offset window (eq. 38 with exact model)
    assert m["max_lyapunov_rate_between_events"] <= 1e-6
    assert m["max_lyapunov_increase_between_events"] <= 1e-6
    assert m["max_abs_commanded_lyapunov_rate_error"] <= 1e-6  # E_T = 0: non-conflicting
    # the torque offset does pump energy in: the window is excluded for a reason
    log = regulation.log
    w = (log["t"] >= 3.0) & (log["t"] < 4.0)
    assert log["Vdot"][w].max() > 1e-3


def test_regulation_error_dynamics_are_exactly_decoupled(regulation):
    # T square and invertible: every task gets exactly its desired force (E_T = 0), so each
    # task's closed loop (eq. 20) has f_err = 0 whatever the other group does
    assert regulation.metrics["max_task_force_command_error"] < 1e-8


def test_regulation_untouched_group_is_decoupled(regulation):
    m = regulation.metrics
    checks = {c["event"]: c for c in m["decoupling"]}
    assert set(checks) == {"kick_A", "move_B"}
    assert m["max_untouched_group_deviation_rad"] == max(
        c["max_deviation_rad"] for c in checks.values()
    )
    # B has settled to ~3e-4 rad when A is kicked: it stays within ~1e-6 rad of its twin
    assert checks["kick_A"]["max_deviation_rad"] < 3e-6
    # A is still recovering from the kick (slowest closed-loop mode ~5.4/s on this leg) when
    # B's setpoint moves: its M_A(q), C_A(q, v) change with q_B, so it is influenced, but
    # by orders of magnitude less than its own residual motion
    a = checks["move_B"]
    assert a["max_deviation_rad"] < 0.1 * a["group_error_at_event_rad"]
    # the disturbed group itself moves by far more than the untouched one
    log = regulation.log
    w = (log["t"] >= 1.0) & (log["t"] <= 2.0)
    moved_A = np.abs(log["q"][w][:, :3] - log["joint_ref"][w][:, :3]).max()
    assert moved_A > 1e4 * checks["kick_A"]["max_deviation_rad"]


def test_regulation_converges(regulation):
    for name, err in regulation.metrics["final_task_errors"].items():
        assert err < 5e-3, name


def test_conflicting_pwow_is_passive_identity_is_not(conflicting_pwow, conflicting_identity):
    p, i = conflicting_pwow.metrics, conflicting_identity.metrics
    log = conflicting_pwow.log
    # within the effort limits (the first ticks ask for more than leg_left_3's 160 Nm: the
    # limited QP commands the best torque within them, eq. 36 does not hold there)
    assert p["max_torque_over_limit_Nm"] == 0 and p["torque_saturation_fraction"] == 0
    lim = robots.load("talos_left_leg").effort_limit
    at_limit = (np.abs(log["tau_cmd"]) >= lim - 1e-6).any(axis=1)
    assert 0 < at_limit.sum() < 10 and log["t"][at_limit].max() < 0.01
    # eq. (43): Vdot_cmd_err = 0 in the conflicting regulation case under PWOW (no limit active)
    assert np.abs(log["Vdot_cmd_err"][~at_limit]).max() < 1e-8
    assert p["max_lyapunov_rate_between_events"] <= 1e-6
    assert np.all(np.diff(conflicting_pwow.log["V"]) <= 1e-9)  # V decreases monotonically
    # eq. (40): with W = Psi the commanded rate error is clearly non-zero
    assert i["max_abs_commanded_lyapunov_rate_error"] > 1e-2


def test_conflicting_settles_to_a_tradeoff(conflicting_pwow):
    # the tasks conflict: none reaches its setpoint, and the robot comes to rest
    errs = conflicting_pwow.metrics["final_task_errors"]
    assert min(errs.values()) > 1e-3
    assert np.abs(conflicting_pwow.log["v"][-1]).max() < 1e-3


@pytest.mark.parametrize("controller", ["id", "pdplus"])
def test_other_controllers_run_on_regulation(controller, tmp_path):
    res = run("fixed-base-conflicting", controller=controller, out_dir=tmp_path, progress=False)
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["controller"] == controller
    assert all(np.isfinite(v) for v in m["final_task_errors"].values())
    assert (tmp_path / "log.npz").is_file() and (tmp_path / "lyapunov.png").is_file()
    assert np.isfinite(res.log["tau_cmd"]).all()


def test_tracking_reports_nonzero_commanded_rate():
    res = run("fixed-base-tracking", progress=False)
    # eq. (46): inconsistent moving references give Vdot_cmd_err != 0 even under PWOW
    assert res.metrics["max_abs_commanded_lyapunov_rate_error"] > 1e-3
    assert np.isfinite(res.log["tau_cmd"]).all()
