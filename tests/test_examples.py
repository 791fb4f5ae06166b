"""Run every script in examples/ through its main() and check what its run() returns."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _load(stem: str):
    spec = importlib.util.spec_from_file_location(f"example_{stem}", EXAMPLES / f"{stem}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_01_panda_stack(capsys: pytest.CaptureFixture[str]) -> None:
    mod = _load("01_panda_stack")
    assert mod.main(["--duration", "0.2"]) == 0
    assert "final hand error" in capsys.readouterr().out
    r = mod.run(duration=2.0)
    # min-jerk move of 10 cm over 1 s, 1 s to settle: the hand ends within 5 mm of the goal
    # (the low-weight posture task conflicts a little), V small and finite
    assert r["hand_error_m"] < 5e-3
    assert np.isfinite(r["V"]) and 0.0 <= r["V"] < 1.0


def test_02_compare(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    mod = _load("02_compare_laws_and_weightings")
    out = tmp_path / "sub" / "compare.png"
    assert mod.main(["--duration", "0.1", "--out", str(out)]) == 0
    assert out.is_file() and out.stat().st_size > 0
    assert "mptc/pwow" in capsys.readouterr().out
    r = mod.run(duration=2.0, out=str(tmp_path / "full.png"))
    tab = r["table"]
    assert set(tab) == {"mptc/pwow", "mptc/identity", "id/pwow", "id/identity"}
    for key in ("mptc/pwow", "mptc/identity", "id/pwow"):
        assert tab[key]["diverged_at"] is None
        assert tab[key]["final_error_m"] < 5e-3
    # once the reference is at rest (regulation), MPTC + PWOW is passive: V never rises
    # (eq. 43), while W = Psi lets the conflicting tasks inject energy (eq. 40)
    assert tab["mptc/pwow"]["max_V_rise_after_1s"] <= 1e-9
    assert tab["mptc/identity"]["max_V_rise_after_1s"] > 1e-6
    # ID with W = Psi diverges on this conflicting stack (README, Fig. 3 table)
    assert tab["id/identity"]["diverged_at"] is not None


def test_03_talos_hybrid_mujoco(capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("mujoco")
    mod = _load("03_talos_hybrid_mujoco")
    assert mod.main(["--duration", "0.05"]) == 0
    assert "stayed up: True" in capsys.readouterr().out
    r = mod.run(duration=1.0)
    assert r["stayed_up"] and r["base_height_m"] > 0.9
    assert r["qp_failures"] == 0
    assert r["force_over_weight"] == pytest.approx(1.0, abs=0.05)


def test_04_own_robot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    mod = _load("04_own_robot")
    assert mod.main(["--folder", str(tmp_path)]) == 0
    assert (tmp_path / "two_link.xml").is_file() and (tmp_path / "two_link.urdf").is_file()
    assert "urdf" in capsys.readouterr().out
    r = mod.run(K=30.0, target=(0.2, 0.1), folder=str(tmp_path / "b"))
    for kind in ("mjcf", "urdf"):
        assert r[kind]["joints"] == ["joint1", "joint2"]
        np.testing.assert_allclose(r[kind]["tau"], r[kind]["expected"], rtol=1e-8, atol=1e-10)
    # the same arm written two ways gives the same torques
    np.testing.assert_allclose(r["mjcf"]["tau"], r["urdf"]["tau"], rtol=1e-8, atol=1e-10)


def test_05_extend(capsys: pytest.CaptureFixture[str]) -> None:
    """The recipes of docs/architecture.md: a task, a law, a contact type of one's own."""
    mod = _load("05_extend")
    assert mod.main(["--duration", "0.05"]) == 0
    assert "octagonal point contacts: QP ok" in capsys.readouterr().out
    r = mod.run(duration=1.5)
    assert r["hand_height_error_m"] < 1e-3  # the hand rose 5 cm
    assert r["V_end"] < 1e-2 * r["V_start"]
    assert r["qp_status"] == "ok"
    assert r["contact_force_over_weight"] == pytest.approx(1.0, abs=1e-3)
    assert r["max_friction_use"] <= 0.7 * np.cos(np.pi / 8) + 1e-9


def test_06_live_targets(capsys: pytest.CaptureFixture[str]) -> None:
    mod = _load("06_live_targets")
    assert mod.main(["--duration", "0.05"]) == 0
    assert "hand tracking error" in capsys.readouterr().out
    r = mod.run(duration=3.0)
    assert r["final_second_max_error_m"] < 3e-3  # a 5 cm circle at 0.5 Hz, tracked
