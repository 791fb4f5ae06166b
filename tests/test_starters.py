"""`mptc new` starters fit every fixed-base robot of example-robot-data (issue 11, item 4).

CI runs a representative set (the four arms that used to diverge, a small and a heavy arm,
a planar robot, a robot with continuous joints, a built-in); the whole list of
bench/starter_robots.py runs with ``MPTC_ALL_STARTERS=1`` (about 2 min).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from _helpers import erd_robot, load_bench
from mptc import robots

bench = load_bench("starter_robots")

REPRESENTATIVE = [
    "kinova_description/robots/kinova.urdf",
    "z1_description/urdf/z1.urdf",
    "xarm_description/urdf/xarm7.urdf",
    "so_arm_description/urdf/so100.urdf",
    "ur_description/urdf/ur10_robot.urdf",
    "asr_twodof_description/urdf/TwoDofs.urdf",
    "double_pendulum_description/urdf/double_pendulum_continuous.urdf",
]
ALL = os.environ.get("MPTC_ALL_STARTERS") == "1"
FILES = bench.FIXED_BASE_FILES if ALL else REPRESENTATIVE
CASES = [str(robots.robots_dir() / f) for f in FILES] + (bench.BUILTIN if ALL else ["panda"])


def test_the_representative_set_is_in_the_list() -> None:
    assert set(REPRESENTATIVE) <= set(bench.FIXED_BASE_FILES)
    assert all((robots.robots_dir() / f).is_file() for f in bench.FIXED_BASE_FILES)


@pytest.mark.parametrize("robot", CASES, ids=lambda c: Path(c).stem)
def test_starter_holds_and_tenfold_damping_warns(robot: str, tmp_path: Path) -> None:
    r = bench.evaluate(robot, duration=2.0, folder=tmp_path)
    if "skipped" in r:
        pytest.skip(r["skipped"])
    assert r["warnings"] == [], r["warnings"]
    assert len(r["warnings_10x_damping"]) >= 1
    assert not r["diverged"] and r["finite"] and r["duration_s"] == pytest.approx(2.0)
    # the tip followed its move: at the end the error is a small part of it (the posture
    # task, which holds the initial posture, pulls against it where the two conflict: on
    # the 2-DoF TwoDofs, with a 2-axis tip task, about 20 %)
    assert r["final_task_errors"]["tip"] < 0.3 * r["goal_m"]
    assert np.isfinite(r["max_speed"]) and r["max_speed"] < 10.0


def _assert_inside_the_margin(robot, q0: np.ndarray, *, only_limited: bool) -> None:
    """Each joint of q0 (``only_limited``: each with a finite range) LIMIT_MARGIN of its range
    inside its position limits."""
    from mptc.starter_design import LIMIT_MARGIN

    x = robot.joint_positions(q0)
    lo, hi = robot.position_lower, robot.position_upper
    ok = np.isfinite(lo) & np.isfinite(hi) & (hi > lo) if only_limited else np.ones(len(x), bool)
    m = LIMIT_MARGIN * (hi - lo)
    assert (x[ok] >= lo[ok] + m[ok] - 1e-9).all() and (x[ok] <= hi[ok] - m[ok] + 1e-9).all()


@pytest.mark.parametrize(
    "rel", [f for f in bench.FIXED_BASE_FILES if "ur3.urdf" not in f], ids=lambda f: Path(f).stem
)
def test_starter_posture_is_inside_the_limits_and_off_singularities(rel: str) -> None:
    """Every file's starter posture: each limited joint LIMIT_MARGIN of its range inside its
    limits, and the tip's position Jacobian on the chosen axes far from singular."""
    from mptc.starter_design import MIN_SIGMA_PER_REACH, _Tip, design_starter

    robot = erd_robot(rel)
    d = design_starter(robot)
    _assert_inside_the_margin(robot, d.q0, only_limited=True)
    tip = _Tip(robot, d.frame)
    rows = ["xyz".index(a) for a in d.axes]
    sigma = np.linalg.svd(tip.jacobian(d.q0)[rows], compute_uv=False)[-1]
    assert sigma >= MIN_SIGMA_PER_REACH * tip.reach(d.q0)
    # the offsets written to the file lead from the reference posture to q0
    dx = np.array([d.q_offset[j] for j in robot.joint_names])
    assert np.allclose(robot.integrate_joints(robot.q_reference, dx), d.q0)


# ------------------------------------------- floating base: `mptc new --base floating` (issue 21)
fbench = load_bench("floating_starters")

#: a humanoid without SRDF (flat-feet posture, soles from four spheres), a quadruped with
#: mesh feet and an SRDF, one with ball feet whose inertias MuJoCo refuses (repair_inertias key)
FLOATING = [
    "g1_description/urdf/g1_29dof_rev_1_0.urdf",
    "go2_description/urdf/go2.urdf",
    "go1_description/urdf/go1.urdf",
]


def test_the_floating_list_holds_files_of_example_robot_data() -> None:
    assert set(FLOATING) <= set(fbench.FLOATING_BASE_FILES)
    assert all((robots.robots_dir() / f).is_file() for f in fbench.FLOATING_BASE_FILES)


@pytest.mark.parametrize("rel", FLOATING, ids=lambda f: Path(f).stem)
def test_floating_starter_checks_clean_and_stands(rel: str, tmp_path: Path) -> None:
    r = fbench.evaluate(rel, duration=2.0, folder=tmp_path)
    assert "skipped" not in r, r.get("skipped")
    assert r["warnings"] == [], r["warnings"]
    assert r["fell"] is False and not r["diverged"] and r["qp_failures"] == 0
    assert r["duration_s"] == pytest.approx(2.0)
    assert r["max_com_error_m"] < 0.01
    assert r["max_joint_limit_violation_rad"] < 1e-3


def test_cli_new_floating_writes_contacts_that_check(tmp_path, monkeypatch, capsys) -> None:
    from mptc.cli import main

    monkeypatch.chdir(tmp_path)
    urdf = str(robots.robots_dir() / "go2_description/urdf/go2.urdf")
    assert main(["new", "dog", "--robot", urdf, "--base", "floating"]) == 0
    text = (tmp_path / "dog.yaml").read_text()
    assert "file: example-robot-data/go2_description/urdf/go2.urdf" in text
    assert "srdf: example-robot-data/go2_description/srdf/go2.srdf" in text
    assert "reference: standing" in text and "on_ground: true" in text
    for foot in ("FL_foot", "FR_foot", "RL_foot", "RR_foot"):
        assert f"frame: {foot}" in text
    assert "damping_ratio: 1.0" in text and "\n    D:" not in text
    capsys.readouterr()
    assert main(["check", "dog.yaml", "--strict"]) == 0
    assert "StabilityWarning" not in capsys.readouterr().out


def test_cli_new_refuses_a_base_the_robot_does_not_have(tmp_path, monkeypatch, capsys) -> None:
    from mptc.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(["new", "arm", "--robot", "panda", "--base", "floating"]) == 2
    assert "fixed base" in capsys.readouterr().err
    assert not (tmp_path / "arm.yaml").exists()


def test_flat_feet_posture_puts_both_soles_flat_and_level() -> None:
    """G1 has no SRDF posture: the neutral one inside the limits has bent knees and tilted
    soles; the starter's small IK makes them flat and level, inside the limit margin."""
    from mptc.starter_floating import design_floating

    robot = erd_robot("g1_description/urdf/g1_29dof_rev_1_0.urdf", floating_base=True)
    d = design_floating(robot)
    assert d.reference is None and [f.kind for f in d.feet] == ["surface", "surface"]
    assert {f.frame for f in d.feet} == {"left_ankle_roll_link", "right_ankle_roll_link"}
    heights = []
    for f in d.feet:
        pl = robot.placement_at(robot.frame_id(f.frame), d.q0)
        R = pl.rotation @ __import__("pinocchio").rpy.rpyToMatrix(*f.rpy)
        assert abs(R[2, 2] - 1.0) < 1e-6  # the sole's normal is vertical
        heights.append(float((pl.translation + pl.rotation @ f.xyz)[2]))
        assert f.half_lengths is not None and min(f.half_lengths) > 0.02
    assert abs(heights[0] - heights[1]) < 1e-5
    _assert_inside_the_margin(robot, d.q0, only_limited=False)


@pytest.mark.parametrize(
    ("rel", "why"),
    [
        ("iris_description/robots/iris.urdf", "not a legged robot"),
        ("bolt_description/robots/bolt.urdf", "two points"),
        ("simple_humanoid_description/urdf/simple_humanoid.urdf", "declare the soles by hand"),
    ],
    ids=["drone", "point-foot biped", "no geometry on the legs"],
)
def test_floating_starter_says_why_a_robot_cannot_stand(rel: str, why: str) -> None:
    from mptc.errors import ModelError
    from mptc.starter import starter_scenario

    robot = erd_robot(rel, floating_base=True)
    with pytest.raises(ModelError, match=why):
        starter_scenario("x", str(robots.robots_dir() / rel), robot)


def test_mjcf_keyframe_is_the_starter_posture(tmp_path: Path) -> None:
    """An MJCF humanoid (G1 converted by MuJoCo) with a keyframe "stand": the starter's
    posture is the keyframe, written as ``reference: keyframe stand`` (no joint offsets),
    its soles are found, and the file checks clean."""
    import xml.etree.ElementTree as ET

    from mptc.scenarios import loader
    from mptc.starter import starter_scenario
    from mptc.starter_floating import design_floating

    path = load_bench("walk_armature_limits").g1_mjcf(tmp_path, None)
    plain = robots.load(str(path))
    # G1's standing posture (soles flat): hips -0.3, knees 0.6, ankles -0.3 rad
    knees = {
        f"{side}_{j}_joint": x for side in ("left", "right") for j, x in robots.G1_STANDING.items()
    }
    qpos = [0.0, 0.0, 0.8, 1.0, 0.0, 0.0, 0.0]  # the free joint: position, quaternion wxyz
    root = ET.parse(path).getroot()
    for j in root.iter("joint"):
        qpos.append(knees.get(str(j.get("name")), 0.0))
    ET.SubElement(
        ET.SubElement(root, "keyframe"), "key", name="stand", qpos=" ".join(map(str, qpos))
    )
    ET.ElementTree(root).write(path)
    robot = robots.load(str(path))
    assert robot.nq == plain.nq
    d = design_floating(robot)
    assert "keyframe 'stand'" in d.note and d.reference == "keyframe stand"
    assert d.q_offset == {}
    for j, x in knees.items():
        assert robot.joint_positions(d.q0)[robot.joint_names.index(j)] == pytest.approx(x)
    assert [f.kind for f in d.feet] == ["surface", "surface"]
    text = starter_scenario("mj", str(path), robot)
    assert "reference: keyframe stand" in text and "q_offset" not in text
    assert "repair_inertias" not in text
    from mptc.gains import scenario_stability

    sc, file = loader.load(__import__("yaml").safe_load(text))
    assert [r.warning for r in scenario_stability(loader.build(sc, file)) if r.warning] == []


def test_cli_new_floating_writes_the_repair_key_mujoco_needs(tmp_path, monkeypatch, capsys) -> None:
    """Go1's URDF has link inertias MuJoCo refuses: `mptc new` writes
    ``repair_inertias: true`` with a comment saying why, and the file runs as written
    through `mptc run` (metrics.json written, the robot standing)."""
    import json

    from mptc.cli import main

    monkeypatch.chdir(tmp_path)
    urdf = str(robots.robots_dir() / "go1_description/urdf/go1.urdf")
    with pytest.warns(UserWarning, match="made physical"):
        assert main(["new", "dog", "--robot", urdf, "--base", "floating"]) == 0
    text = (tmp_path / "dog.yaml").read_text()
    robot_block = text.split("\nrobot:", 1)[1].split("\nduration:", 1)[0]
    assert "repair_inertias: true" in robot_block and "MuJoCo refuses" in robot_block
    with pytest.warns(UserWarning, match="made physical"):
        code = main(["run", "dog.yaml", "--out", "out", "--set", "duration=0.3", "--no-plots"])
    assert code == 0
    m = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert m["fell"] is False and m["qp_failures"] == 0


def test_floating_starter_writes_no_repair_key_for_physical_inertias(tmp_path: Path) -> None:
    from mptc.starter_floating import needs_inertia_repair

    go2 = erd_robot("go2_description/urdf/go2.urdf", floating_base=True)
    go1 = erd_robot("go1_description/urdf/go1.urdf", floating_base=True)
    assert not needs_inertia_repair(go2) and needs_inertia_repair(go1)
    assert not needs_inertia_repair(robots.load("talos"))  # a built-in: no file key at all


def test_wild_bench_mjcf_of_a_refused_urdf_needs_no_repair(tmp_path: Path, monkeypatch) -> None:
    """bench/wild_robots.py's MJCF of Go1 (whose URDF inertias MuJoCo refuses): a floating
    robot with the URDF's joints, physical inertias (no repair key in its starter)."""
    wild = load_bench("wild_robots")
    from mptc.robot_files import inertial_problems
    from mptc.starter_floating import needs_inertia_repair

    path = wild.to_mjcf("go1_description/urdf/go1.urdf", tmp_path, {})
    assert path.suffix == ".xml" and inertial_problems(path) == []
    mj = robots.load(str(path))
    urdf = erd_robot("go1_description/urdf/go1.urdf", floating_base=True)
    assert mj.floating_base and sorted(mj.joint_names) == sorted(urdf.joint_names)
    assert not needs_inertia_repair(mj)


def test_bench_mjcf_conversion_writes_armature_and_keyframe(tmp_path: Path, monkeypatch) -> None:
    """bench/_robots.py's URDF -> MJCF (shared by wild_robots and walk_armature_limits): a
    floating robot with the URDF's joints, the default joint armature on every joint and the
    keyframe ``stand`` at the angles given."""
    import xml.etree.ElementTree as ET

    _robots = load_bench("_robots")
    g1 = robots.load("g1")
    path = _robots.write_mjcf(
        g1, tmp_path / "g1.xml", keyframe={"left_knee_joint": 0.6}, armature=0.1
    )
    mj = robots.load(str(path))
    assert mj.floating_base and sorted(mj.joint_names) == sorted(g1.joint_names)
    assert np.allclose(mj.model.armature[mj.n_base :], 0.1)
    (key,) = ET.parse(path).getroot().iter("key")
    qpos = [float(x) for x in str(key.get("qpos")).split()]
    assert len(qpos) == mj.nq and qpos[7:].count(0.6) == 1
