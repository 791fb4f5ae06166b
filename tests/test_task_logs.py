"""Per-row task errors with units and Cartesian targets in the log (issue 14 item 3)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import mptc
from mptc.model import RobotModel

URDF = Path(__file__).parent / "data" / "mixed_joints.urdf"


@pytest.fixture(scope="module")
def conflicting(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "c"
    res = mptc.run_scenario("fixed-base-conflicting", {"duration": 0.2}, out=out, plots=False)
    return res, mptc.load_run(out)


def test_row_errors_are_the_task_errors_rows(conflicting):
    res, rec = conflicting
    log = rec.log
    labels, units = list(log["task_row_labels"]), list(log["task_row_units"])
    rows = log["task_error_rows"]
    assert rows.shape == (log["t"].size, len(labels)) == log["task_velocity_error_rows"].shape
    # the per-task norm is the norm of the task's own rows
    from mptc.scenarios import loader

    built = loader.build(*loader.load("fixed-base-conflicting"))
    start = 0
    for k, e in enumerate(built.stack.entries):
        assert labels[start : start + e.task.dim] == e.task.row_labels()
        np.testing.assert_allclose(
            np.linalg.norm(rows[:, start : start + e.task.dim], axis=1),
            log["task_error"][:, k],
            rtol=1e-12,
        )
        start += e.task.dim
    assert start == len(labels)
    sole = [i for i, lab in enumerate(labels) if lab.startswith("foot.")]
    assert [units[i] for i in sole] == ["m", "m", "m", "rad", "rad", "rad"]


def test_cartesian_target_and_pose_are_the_task_reference_and_the_frame(conflicting):
    res, rec = conflicting
    log = rec.log
    names = list(log["cartesian_task_names"])
    assert names == ["foot"]
    model = mptc.robots.load(res.scenario.robot)
    fid = model.frame_id("left_sole_link")
    for i in (0, len(log["t"]) // 2, -1):
        q = log["q"][i]
        model.update(q, np.zeros(model.nv))
        pl = model.frame(fid).placement
        pose = log["cartesian_pose"][i, 0]
        np.testing.assert_allclose(pose[:3], pl.translation, atol=1e-12)
        np.testing.assert_allclose(
            pin.Quaternion(pose[3:]).toRotationMatrix(), pl.rotation, atol=1e-12
        )
        target = log["cartesian_target"][i, 0]
        assert abs(np.linalg.norm(target[3:]) - 1.0) < 1e-12
        # the position rows of x_err are target - actual (eq. 7)
        x_err = log["task_error_rows"][i, list(log["task_row_labels"]).index("foot.x")]
        assert x_err == pytest.approx(target[0] - pose[0], abs=1e-12)


def test_joint_rows_have_their_joint_units():
    model = RobotModel.from_urdf(str(URDF))
    task = mptc.JointTask(model, ["j1_continuous", "j2_revolute", "j3_prismatic"])
    assert task.row_units() == ["rad", "rad", "m"]
    merged = mptc.fully_decoupled(_stack(model, task))
    assert [e.task.row_units()[0] for e in merged.entries] == ["rad", "rad", "m"]


def _stack(model, task):
    stack = mptc.TaskStack(model)
    stack.add(task, mptc.MPTCLaw(K=10, D=1))
    return stack


def test_row_owners_name_the_scenario_tasks_at_every_granularity():
    """FD-PTC and FC-PTC stacks log which scenario task each row is (the campaign's per-task
    columns and plots group rows by it)."""
    base = mptc.run_scenario("fixed-base-conflicting", {"duration": 0.02}, plots=False)
    want = list(base.log["task_row_owner"])
    assert want == ["A"] * 3 + ["B"] * 3 + ["foot"] * 6
    for g in ("fully_decoupled", "fully_coupled"):
        res = mptc.run_scenario(
            "fixed-base-conflicting", {"duration": 0.02, "granularity": g}, plots=False
        )
        assert list(res.log["task_row_owner"]) == want


def test_com_reference_is_found_at_every_granularity_and_absent_without_a_com_task():
    """FD-PTC / FC-PTC stacks split or merge the CoM task: its reference is still logged (it
    used to be 0, so max_com_error_m read |CoM| ~ 0.9 m); without a CoM task there is no CoM
    error to report (None), rather than |CoM|."""
    ov = {"duration": 0.01}
    ref = mptc.run_scenario("talos-stand", ov, plots=False)
    for g in ("fully_decoupled", "fully_coupled"):
        res = mptc.run_scenario("talos-stand", {**ov, "granularity": g}, plots=False)
        np.testing.assert_allclose(res.log["com_ref"], ref.log["com_ref"], atol=1e-15)
        assert res.metrics["max_com_error_m"] < 0.01
    wall = mptc.run_scenario("panda-wall", ov, plots=False)
    assert np.isnan(wall.log["com_ref"]).all() and wall.metrics["max_com_error_m"] is None
