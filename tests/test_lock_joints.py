"""Locked joints (scenario key ``robot.lock_joints``, :func:`mptc.robots.lock`): joints that
move no mass (a finger without <inertial>) make the mass matrix singular; locking them at the
reference posture gives a model, and a MuJoCo plant, that stand (issue 21: romeo.urdf)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from mptc import robots
from mptc.errors import ModelError
from mptc.sim.mujoco_build import build_mjmodel

#: a 3-link arm whose last link ("finger") has no <inertial>: it moves no mass
ARM = """<robot name="arm">
  <link name="world"/>
  <link name="l1"><inertial><mass value="2"/><origin xyz="0 0 0.2"/>
    <inertia ixx="0.03" iyy="0.03" izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l2"><inertial><mass value="1"/><origin xyz="0 0 0.15"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="finger"/>
  <joint name="j1" type="revolute"><parent link="world"/><child link="l1"/>
    <axis xyz="0 1 0"/><limit effort="50" velocity="5" lower="-2" upper="2"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.4"/><axis xyz="0 1 0"/>
    <limit effort="30" velocity="5" lower="-2" upper="2"/></joint>
  <joint name="finger_joint" type="revolute"><parent link="l2"/><child link="finger"/>
    <origin xyz="0 0 0.3"/><axis xyz="1 0 0"/>
    <limit effort="1" velocity="5" lower="-1" upper="1"/></joint>
</robot>
"""

SRDF = """<robot name="arm"><group_state name="home" group="all">
  <joint name="j1" value="0.3"/><joint name="j2" value="-0.5"/>
  <joint name="finger_joint" value="0.7"/></group_state></robot>
"""


@pytest.fixture
def arm(tmp_path: Path) -> tuple[Path, Path]:
    urdf, srdf = tmp_path / "arm.urdf", tmp_path / "arm.srdf"
    urdf.write_text(ARM)
    srdf.write_text(SRDF)
    return urdf, srdf


def test_a_massless_joint_is_refused_with_the_key_that_locks_it(arm):
    with pytest.raises(
        ModelError, match=r"finger_joint move no mass.*lock_joints: \[finger_joint\]"
    ):
        robots.read_file(arm[0], floating_base=False)


def test_locked_joint_is_held_at_the_reference_posture(arm):
    urdf, srdf = arm
    robot = robots.load_file(
        urdf, floating_base=False, srdf=srdf, reference="home", lock_joints=["finger_joint"]
    )
    assert robot.joint_names == ["j1", "j2"]
    assert robot.locked_joints == ("finger_joint",)
    np.testing.assert_allclose(robot.q_reference, [0.3, -0.5], atol=1e-15)
    # the finger frame sits where the full model puts it at the SRDF posture (finger at 0.7)
    full = pin.buildModelFromUrdf(str(urdf))
    fd = full.createData()
    pin.framesForwardKinematics(full, fd, np.array([0.3, -0.5, 0.7]))
    robot.update(robot.q_reference, np.zeros(2))
    fid = robot.model.getFrameId("finger")
    M = robot.frame(fid).placement
    ref = fd.oMf[full.getFrameId("finger")]
    np.testing.assert_allclose(M.homogeneous, ref.homogeneous, atol=1e-12)
    # and the mass matrix is now positive definite
    np.linalg.cholesky(pin.crba(robot.model, robot.model.createData(), robot.q_reference))


def test_the_mujoco_plant_welds_the_locked_joint(arm):
    urdf, srdf = arm
    robot = robots.load_file(
        urdf, floating_base=False, srdf=srdf, reference="home", lock_joints=["finger_joint"]
    )
    m = build_mjmodel(robot)[0]
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, i) for i in range(m.njnt)]
    assert names == ["j1", "j2"]
    assert m.nu == 2


@pytest.mark.parametrize(
    ("joints", "match"),
    [
        (["nope"], r"\['nope'\].*its joints: j1, j2, finger_joint"),
        (["j1", "j2", "finger_joint"], "every joint"),
    ],
)
def test_bad_lock_joints_are_refused(arm, joints, match):
    robot = robots.read_file(arm[0], floating_base=False, check_mass=False)
    with pytest.raises(ModelError, match=match):
        robots.lock(robot, joints)


def test_locking_a_joint_that_moves_mass_is_allowed_and_a_still_singular_model_is_not(arm):
    robot = robots.read_file(arm[0], floating_base=False, check_mass=False)
    with pytest.raises(ModelError, match="finger_joint move no mass"):
        robots.lock(robot, ["j2"])  # the finger still moves no mass
    assert robots.lock(robot, ["j2", "finger_joint"]).joint_names == ["j1"]


def test_scenario_key_lock_joints(arm, tmp_path):
    from mptc.scenarios import loader

    urdf, srdf = arm
    f = tmp_path / "arm.yaml"
    f.write_text(
        f"""name: arm
robot: {{file: {urdf}, srdf: {srdf}, reference: home, lock_joints: [finger_joint]}}
duration: 0.05
simulator: {{type: pinocchio, dt: 0.001}}
tasks:
  - {{name: posture, type: joint, joints: all, K: 50, D: 5}}
"""
    )
    sc, file = loader.load(str(f))
    built = loader.build(sc, file)
    assert built.controller.model.joint_names == ["j1", "j2"]
    f.write_text(f.read_text().replace("[finger_joint]", "[thumb]"))
    sc, file = loader.load(str(f))
    with pytest.raises(Exception, match=r"robot.lock_joints.*\['thumb'\]"):
        loader.build(sc, file)


def test_mptc_new_locks_romeos_fingers_and_the_starter_stands(tmp_path):
    """romeo.urdf (example-robot-data): 24 finger joints move no mass; `mptc new` locked
    them (it refused the file before), and the starter stands 1 s with 0 QP failures."""
    src = robots.robots_dir() / "romeo_description/urdf/romeo.urdf"
    run = [sys.executable, "-m", "mptc.cli"]
    out = subprocess.run(
        [*run, "new", "romeo_full", "--robot", str(src), "--base", "floating"],
        cwd=tmp_path, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    text = (tmp_path / "romeo_full.yaml").read_text()
    assert "lock_joints: [LFinger21" in text and "RThumb3]" in text
    res = subprocess.run(
        [*run, "run", "romeo_full.yaml", "--set", "duration=1", "--out", "o", "--no-plots"],
        cwd=tmp_path, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    import json

    m = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert m["fell"] is False and m["qp_failures"] == 0
    assert m["max_com_error_m"] < 0.01


def test_a_point_mass_link_is_repaired_as_a_solid_sphere(tmp_path):
    """A moving link with a mass and a zero inertia tensor (iCub's head: 1.34 kg, all
    moments 0) becomes a sphere of its mass at POINT_MASS_DENSITY: 2/5 m r^2."""
    from mptc.robot_files import POINT_MASS_DENSITY, physical_inertias

    src = tmp_path / "point.urdf"
    src.write_text(
        ARM.replace("<link name=\"finger\"/>", "<link name=\"finger\"><inertial><mass value=\"1.34\"/>"
                    "<inertia ixx=\"0\" iyy=\"0\" izz=\"0\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/></inertial></link>")
    )  # fmt: skip
    dst = tmp_path / "fixed.urdf"
    assert physical_inertias(src, dst, moving={"l1", "l2", "finger"}) == ["finger"]
    r = (3 * 1.34 / (4 * np.pi * POINT_MASS_DENSITY)) ** (1 / 3)
    model = pin.buildModelFromUrdf(str(dst))
    inertia = model.inertias[model.getJointId("finger_joint")].inertia
    np.testing.assert_allclose(inertia, 0.4 * 1.34 * r * r * np.eye(3), rtol=1e-12)
    assert 0.06 < r < 0.07  # a head-sized sphere, not a 1e-9 kg m^2 point
    robot = robots.read_file(dst, floating_base=False)  # the mass matrix is regular now
    mujoco.MjModel.from_xml_path(str(dst))  # and MuJoCo takes it
    assert robot.nv == 3


def test_a_starter_on_tilted_srdf_soles_flattens_the_feet():
    """iCub's SRDF half_sitting stands on soles tilted by ~3.7 deg; the starter turns the
    legs towards flat (as far as the joint limits let it) and says how far in its note."""
    import warnings

    from mptc.starter_floating import MAX_SOLE_TILT, design_floating, find_feet, sole_tilt

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = robots.load(
            str(robots.robots_dir() / "icub_description/robots/icub.urdf"), floating_base=True
        )
        d = design_floating(robot)
        q_srdf = robots.with_reference(robot, d.srdf, d.reference).q_reference
    before = sole_tilt(robot, q_srdf, find_feet(robot, q_srdf))
    after = sole_tilt(robot, d.q0, d.feet)
    assert np.degrees(before) > 3.0 > MAX_SOLE_TILT
    # the joint limits (LIMIT_MARGIN inside) leave iCub's soles ~1.5 deg off flat
    assert after < 0.5 * before
    assert f"{np.degrees(before):.1f} deg in the file's posture" in d.note
    assert f"{np.degrees(after):.1f} deg within the joint limits" in d.note
    assert d.q_offset  # the legs' turns, written as initial_state.q_offset
