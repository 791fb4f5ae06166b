"""`mptc new` starters fit every fixed-base robot of example-robot-data (issue 11, item 4).

CI runs a representative set (the four arms that used to diverge, a small and a heavy arm,
a planar robot, a robot with continuous joints, a built-in); the whole list of
bench/starter_robots.py runs with ``MPTC_ALL_STARTERS=1`` (about 2 min).
"""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import numpy as np
import pytest

from mptc import robots

_spec = importlib.util.spec_from_file_location(
    "starter_robots", Path(__file__).parents[1] / "bench" / "starter_robots.py"
)
assert _spec is not None and _spec.loader is not None
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)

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


@pytest.mark.parametrize(
    "rel", [f for f in bench.FIXED_BASE_FILES if "ur3.urdf" not in f], ids=lambda f: Path(f).stem
)
def test_starter_posture_is_inside_the_limits_and_off_singularities(rel: str) -> None:
    """Every file's starter posture: each limited joint LIMIT_MARGIN of its range inside its
    limits, and the tip's position Jacobian on the chosen axes far from singular."""
    from mptc.starter_design import LIMIT_MARGIN, MIN_SIGMA_PER_REACH, _Tip, design_starter

    robot = robots.load(str(robots.robots_dir() / rel))
    d = design_starter(robot)
    x = robot.joint_positions(d.q0)
    lo, hi = robot.position_lower, robot.position_upper
    ok = np.isfinite(lo) & np.isfinite(hi) & (hi > lo)
    m = LIMIT_MARGIN * (hi - lo)
    assert (x[ok] >= lo[ok] + m[ok] - 1e-9).all() and (x[ok] <= hi[ok] - m[ok] + 1e-9).all()
    tip = _Tip(robot, d.frame)
    rows = ["xyz".index(a) for a in d.axes]
    sigma = np.linalg.svd(tip.jacobian(d.q0)[rows], compute_uv=False)[-1]
    assert sigma >= MIN_SIGMA_PER_REACH * tip.reach(d.q0)
    # the offsets written to the file lead from the reference posture to q0
    dx = np.array([d.q_offset[j] for j in robot.joint_names])
    assert np.allclose(robot.integrate_joints(robot.q_reference, dx), d.q0)
