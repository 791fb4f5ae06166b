"""The mptc command line: help, list, run, and bad scenario files (exit code 2, clear message)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from mptc import kernel
from mptc.cli import main
from mptc.errors import ScenarioError
from mptc.scenarios import loader

BASE = Path(loader.scenario_path("fixed-base-regulation")).read_text()


@pytest.mark.parametrize(
    "args",
    [
        ["--help"],
        ["run", "--help"],
        ["list", "--help"],
        ["check", "--help"],
        ["new", "--help"],
        ["compare", "--help"],
    ],
)
def test_help_works_for_every_subcommand(args):
    out = subprocess.run([sys.executable, "-m", "mptc.cli", *args], capture_output=True, text=True)
    assert out.returncode == 0
    assert "usage: mptc" in out.stdout


def test_list_names_scenarios_and_robots(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for name in (
        "fixed-base-regulation",
        "fixed-base-conflicting",
        "fixed-base-tracking",
        "talos_left_leg",
        "panda",
        "talos",
    ):
        assert name in out


def test_comparison_folders_are_named_after_the_scenario(tmp_path):
    # a built-in name: its name; both axes compared: both values, in order
    short = ["--set", "duration=0.02", "--no-plots", "--quiet"]
    out = tmp_path / "builtin"
    argv = ["run", "fixed-base-regulation", "--weighting", "pwow,identity", "--out", str(out)]
    assert main([*argv, *short]) == 0
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == [
        "fixed-base-regulation-identity",
        "fixed-base-regulation-pwow",
    ]
    # a user file: the ``name`` key (not the file's stem), made safe for a folder name
    f = tmp_path / "copy.yaml"
    f.write_text(BASE.replace("name: fixed-base-regulation", "name: my arm/v2"))
    out = tmp_path / "user"
    argv = ["run", str(f), "--controller", "mptc,id", "--weighting", "identity", "--out", str(out)]
    assert main([*argv, *short]) == 0
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == [
        "my_arm_v2-id-identity",
        "my_arm_v2-mptc-identity",
    ]
    assert (
        json.loads((out / "my_arm_v2-id-identity" / "metrics.json").read_text())["controller"]
        == "id"
    )


def test_comparison_label_is_one_safe_folder_name():
    from mptc.cli import comparison_label

    assert comparison_label("talos-stand", None, "pwow") == "talos-stand-pwow"
    assert comparison_label("../up", "id", None) == "_up-id"
    assert "/" not in comparison_label("a/b\\c", "mptc", "identity")


def test_run_writes_metrics_log_and_plots(tmp_path, capsys):
    short = BASE.replace("duration: 5.0", "duration: 0.3")
    f = tmp_path / "short.yaml"
    f.write_text(short)
    out = tmp_path / "out"
    assert main(["run", str(f), "--controller", "mptc,id", "--out", str(out), "--quiet"]) == 0
    # a user file's runs are named after its scenario (its ``name`` key), not "file"
    for sub in ("fixed-base-regulation-mptc", "fixed-base-regulation-id"):
        m = json.loads((out / sub / "metrics.json").read_text())
        for key in (
            "max_lyapunov_rate_between_events",
            "max_abs_commanded_lyapunov_rate_error",
            "final_task_errors",
            "controller_tick_median_us",
        ):
            assert key in m
        assert m["compiled_kernel"] is kernel.in_use()
        assert (out / sub / "log.npz").is_file()
        assert (out / sub / "joints.png").is_file()
    assert (out / "comparison.png").is_file()
    table = capsys.readouterr().out
    assert "mptc/pwow" in table and "id/pwow" in table
    # the finished runs compare side by side
    assert (
        main(
            [
                "compare",
                str(out / "fixed-base-regulation-mptc"),
                str(out / "fixed-base-regulation-id"),
                "--out",
                str(tmp_path / "c"),
            ]
        )
        == 0
    )
    table = capsys.readouterr().out
    assert (
        "fixed-base-regulation-mptc: mptc/pwow" in table
        and "max_abs_commanded_lyapunov_rate_error" in table
    )
    assert (tmp_path / "c" / "comparison.png").is_file()
    assert main(["compare", str(tmp_path)]) == 2  # not a run folder


def _bad(tmp_path: Path, text: str) -> Path:
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    return f


@pytest.mark.parametrize(
    ("edit", "expect"),
    [
        (("duration: 5.0", "duraton: 5.0"), "unknown key 'duraton'"),
        (("duration: 5.0", "duration: fast"), "duration"),
        (("K: 300 ", "K: -300 "), "positive definite"),
        (("robot: talos_left_leg", "robot: no_such_robot"), "unknown robot"),
        (("leg_left_1_joint, leg_left_2", "leg_left_9_joint, leg_left_2"), "unknown joint"),
        (("task: A, delta", "task: Z, delta"), "unknown task"),
    ],
)
def test_bad_scenario_gives_one_clear_message_and_exit_2(tmp_path, capsys, edit, expect):
    text = BASE.replace(*edit)
    assert text != BASE, edit
    f = _bad(tmp_path, text)
    assert main(["run", str(f), "--quiet", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert expect in err
    assert str(f) in err
    assert "Traceback" not in err


def test_unknown_frame_lists_valid_frames(tmp_path):
    text = (
        loader.scenario_path("fixed-base-conflicting")
        .read_text()
        .replace("frame: left_sole_link", "frame: left_soul_link")
    )
    f = _bad(tmp_path, text)
    sc, path = loader.load(str(f))
    with pytest.raises(ScenarioError) as exc:
        loader.build(sc, path)
    assert "left_soul_link" in str(exc.value) and "left_sole_link" in str(exc.value)
    assert "tasks[2]" in str(exc.value)


def test_unknown_scenario_name(capsys):
    assert main(["run", "no-such-scenario"]) == 2
    assert "fixed-base-regulation" in capsys.readouterr().err


def test_check_validates_without_running(tmp_path, capsys):
    assert main(["check", "fixed-base-conflicting"]) == 0
    assert "ok" in capsys.readouterr().out
    f = _bad(tmp_path, BASE.replace("duration: 5.0", "duraton: 5.0"))
    assert main(["check", str(f)]) == 2
    assert "unknown key 'duraton'" in capsys.readouterr().err


@pytest.mark.parametrize("robot", ["panda", "talos"])
def test_new_writes_a_starter_that_checks(tmp_path, monkeypatch, capsys, robot):
    monkeypatch.chdir(tmp_path)
    assert main(["new", "mine", "--robot", robot]) == 0
    text = (tmp_path / "mine.yaml").read_text()
    assert text.startswith("# mine:") and f"robot: {robot}" in text
    assert main(["check", "mine.yaml"]) == 0
    assert main(["new", "mine", "--robot", robot]) == 2  # no silent overwrite
    assert main(["new", "mine", "--robot", robot, "--force"]) == 0


def test_the_short_warning_format_is_installed_once():
    """Every ``main()`` installs it; wrapping it again each time overflowed the stack after
    ~1,000 calls in one process (the test suite's INTERNALERROR on the next warning)."""
    import warnings

    from mptc import cli

    for _ in range(1200):
        cli._short_stability_warnings()
    assert "UserWarning" in warnings.formatwarning("x", UserWarning, "f.py", 1)
