"""Floating-base scenarios in MuJoCo (shortened): Talos stands, sways and survives pushes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mptc.run import run
from mptc.scenarios import loader


def _short(tmp_path: Path, name: str, duration: float, extra: dict[str, str] | None = None) -> str:
    text = loader.scenario_path(name).read_text()
    text = "\n".join(
        f"duration: {duration}" if line.startswith("duration:") else line
        for line in text.splitlines()
    )
    for a, b in (extra or {}).items():
        assert a in text, a
        text = text.replace(a, b)
    f = tmp_path / f"{name}.yaml"
    f.write_text(text + "\n")
    return str(f)


@pytest.fixture(scope="module")
def stand_runs(tmp_path_factory):
    path = _short(tmp_path_factory.mktemp("stand"), "talos-stand", 3.0)
    return {c: run(path, controller=c, progress=False) for c in ("mptc", "id")}


@pytest.mark.parametrize("controller", ["mptc", "id"])
def test_talos_stands_and_sways(stand_runs, controller):
    m = stand_runs[controller].metrics
    assert m["fell"] is False
    assert m["qp_failures"] == m["qp_recoveries"] == m["max_consecutive_qp_failures"] == 0
    assert m["max_com_error_m"] < 0.02  # tracks the +-5 cm lateral sway
    assert m["max_foot_slip_m"] < 0.01
    assert abs(m["contact_force_sum_over_weight"] - 1.0) < 0.05
    log = stand_runs[controller].log
    assert np.isfinite(log["tau_cmd"]).all()
    # the sway is really there: the CoM moves laterally by several centimetres
    assert np.ptp(log["com"][:, 1]) > 0.05


def test_commanded_wrenches_respect_the_sole_constraints(stand_runs):
    log = stand_runs["mptc"].log
    w = log["wrench_cmd"]
    fz = w[:, :, 2]
    assert (fz >= 10.0 - 1e-6).all()  # f_min of the scenario
    assert (np.abs(w[:, :, 0]) <= 0.7 * fz + 1e-6).all()
    assert (np.abs(w[:, :, 3]) <= 0.055 * fz + 1e-6).all()  # CoP y within the half width
    assert (np.abs(w[:, :, 4]) <= 0.09 * fz + 1e-6).all()  # CoP x within the half length


def test_push_sweep_reports_largest_survived_push(tmp_path):
    path = _short(
        tmp_path,
        "talos-push",
        2.0,
        {
            "impulses: [10, 20, 30, 40, 50, 60, 80, 100]": "impulses: [10, 200]",
            "directions: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]": "directions: [[1.0, 0.0, 0.0]]",
        },
    )
    m = run(path, progress=False).metrics
    trials = [(t["impulse_Ns"], t["fell"]) for t in m["push_trials"]]
    assert trials == [(10.0, False), (200.0, True)]  # 200 Ns (2000 N for 0.1 s) topples Talos
    assert m["largest_survived_push_Ns"] == 10.0


@pytest.mark.parametrize(
    ("edit", "expect"),
    [
        (
            ("frame: left_sole_link, type: surface", "frame: left_soul_link, type: surface"),
            "unknown frame",
        ),
        (
            (
                "length: 0.18, width: 0.11, mu: 0.7, f_min: 10}\n  - {name: right",
                "length: 0.0, width: 0.11, mu: 0.7, f_min: 10}\n  - {name: right",
            ),
            "contacts[0].length",  # refused on load, the range of SurfaceContact's length
        ),
        (
            (
                "width: 0.11, mu: 0.7, f_min: 10}\n  - {name: right",
                "width: 0.11, mu: 0.0, f_min: 10}\n  - {name: right",
            ),
            "mu",
        ),
        (('joints: ["leg_*"]', 'joints: ["leg_*", "wheel_joint"]'), "unknown joint"),
    ],
)
def test_bad_floating_scenarios_fail_before_the_simulation(tmp_path, capsys, edit, expect):
    from mptc.cli import main

    text = loader.scenario_path("talos-stand").read_text()
    assert edit[0] in text, edit[0]
    f = tmp_path / "bad.yaml"
    f.write_text(text.replace(*edit))
    assert main(["run", str(f), "--quiet", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert expect in err and str(f) in err
    assert not (tmp_path / "o" / "metrics.json").exists()
