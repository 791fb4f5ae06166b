"""User robots from MJCF / URDF files, plant model error and external-wrench events."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mptc import Controller, JointTask, MPTCLaw, TaskStack, robots
from mptc.errors import ScenarioError
from mptc.run import run
from mptc.scenarios import loader

ARM = """<mujoco model="arm2">
  <worldbody>
    <body name="link1" pos="0 0 0">
      <joint name="j1" type="hinge" axis="0 1 0"/>
      <geom type="capsule" fromto="0 0 0 0.5 0 0" size="0.04" mass="2"/>
      <body name="link2" pos="0.5 0 0">
        <joint name="j2" type="hinge" axis="0 1 0"/>
        <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.03" mass="1"/>
        <site name="tip" pos="0.4 0 0"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_user_mjcf_robot_gets_finite_torques(tmp_path: Path):
    f = tmp_path / "arm2.xml"
    f.write_text(ARM)
    model = robots.load(str(f))
    assert model.nv == 2 and model.joint_names == ["j1", "j2"]
    assert abs(model.mass - 3.0) < 1e-9
    stack = TaskStack(model)
    stack.add(JointTask(model, ["j1", "j2"]), MPTCLaw(50, 5))
    tau = Controller(stack).compute(np.array([0.3, -0.2]), np.zeros(2)).tau
    # at rest with a constant reference: gravity compensation + stiffness
    terms = model.terms
    assert np.allclose(tau, terms.tau_g + 50 * (0 - np.array([0.3, -0.2])), atol=1e-9)


def test_user_urdf_path_loads():
    path = robots.robots_dir() / "ur_description/urdf/ur5_robot.urdf"
    model = robots.load(str(path))
    assert model.nv == 6


def _scenario(tmp_path: Path, extra_events: str, plant: str) -> Path:
    text = loader.scenario_path("fixed-base-regulation").read_text()
    text = text.replace("duration: 5.0", "duration: 0.6")
    text = text.replace("  integrator: rk4\n", f"  integrator: rk4\n  plant: {plant}\n")
    text = text.replace("decoupling_checks:", extra_events + "\ndecoupling_checks:")
    f = tmp_path / "s.yaml"
    f.write_text(text)
    return f


WRENCH = (
    "  - {type: external_wrench, name: push, start: 0.2, end: 0.4, frame: left_sole_link,"
    " wrench: [40, 0, 0, 0, 0, 0]}"
)


def test_external_wrench_moves_the_foot_and_shows_in_vdot_real(tmp_path: Path):
    with_push = run(str(_scenario(tmp_path, WRENCH, "{}")), progress=False)
    log = with_push.log
    w = (log["t"] > 0.2) & (log["t"] < 0.4)
    # eq. (33): the unmodelled wrench is the only source of Vdot_real
    assert np.abs(log["Vdot_real"][w]).max() > 1e-2
    assert np.abs(log["Vdot_real"][~w & (log["t"] < 0.19)]).max() < 1e-8


def test_plant_model_error_shows_in_vdot_real(tmp_path: Path):
    res = run(
        str(_scenario(tmp_path, "", "{mass_scale: 1.2, viscous_friction: 0.5}")), progress=False
    )
    assert np.abs(res.log["Vdot_real"]).max() > 1e-3
    assert all(e < 0.5 for e in res.metrics["final_task_errors"].values())


HOPPER = """<mujoco model="hop"><worldbody><body name="torso" pos="0 0 1">
<geom type="sphere" size="0.1" mass="5"/><body name="leg"><joint name="knee" type="hinge" axis="0 1 0"/>
<geom type="capsule" fromto="0 0 0 0 0 -0.5" size="0.03" mass="1"/></body></body></worldbody></mujoco>
"""


def test_floating_base_mjcf_robot(tmp_path: Path):
    f = tmp_path / "hop.xml"
    f.write_text(HOPPER)
    model = robots.load(str(f), floating_base=True)
    assert model.floating_base and (model.nq, model.nv) == (8, 7)
    assert model.joint_names == ["knee"]
    assert abs(model.mass - 6.0) < 1e-9


def _stand_with_event(task: str) -> list[str]:
    event = (
        f"[{{type: reference_change, name: shift, at: 0.5, task: {task},"
        " reference: {type: constant, value: reference, offset: [0.0, 0.02, 0.0]}}]"
    )
    return [f"events={event}"]


def test_reference_change_moves_a_com_task():
    scenario, file = loader.load("talos-stand", _stand_with_event("com"))
    built = loader.build(scenario, file)
    (change,) = built.schedule.events
    com_ref = loader._com(built.model, built.model.q_reference)
    assert np.allclose(change.reference(0.0)[0], com_ref + [0.0, 0.02, 0.0], atol=1e-12)


def test_reference_change_on_a_task_without_a_reference_is_a_scenario_error():
    scenario, file = loader.load("talos-stand", _stand_with_event("angular_momentum"))
    with pytest.raises(ScenarioError) as info:
        loader.build(scenario, file)
    msg = str(info.value)
    assert "angular_momentum task" in msg and "events[0].task" in msg
