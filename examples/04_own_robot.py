"""Load your own robot from a URDF or MJCF file with mptc.robots.load(path).

Shows: a tiny 2-link arm written as MJCF and as URDF into a temporary folder, both loaded
with robots.load(path), a JointTask stack (MPTC law) on each, and the torques it computes.
At rest (v = 0) with one task covering all joints, tau = gravity torque + K (q_ref - q).

Run:  python examples/04_own_robot.py [--K 50] [--target 0.4 -0.3]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
import pinocchio as pin

from mptc import Controller, JointTask, MPTCLaw, TaskStack, robots
from mptc.references import Constant

MJCF = """<mujoco model="two_link">
  <worldbody>
    <body name="link1" pos="0 0 0.5">
      <joint name="joint1" type="hinge" axis="0 1 0"/>
      <inertial pos="0.15 0 0" mass="1.0" diaginertia="0.001 0.008 0.008"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02"/>
      <body name="link2" pos="0.3 0 0">
        <joint name="joint2" type="hinge" axis="0 1 0"/>
        <inertial pos="0.125 0 0" mass="0.5" diaginertia="0.0005 0.003 0.003"/>
        <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.02"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="joint1" ctrlrange="-50 50"/>
    <motor joint="joint2" ctrlrange="-50 50"/>
  </actuator>
</mujoco>
"""

URDF = """<?xml version="1.0"?>
<robot name="two_link">
  <link name="base"/>
  <link name="link1">
    <inertial><origin xyz="0.15 0 0"/><mass value="1.0"/>
      <inertia ixx="0.001" iyy="0.008" izz="0.008" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="link2">
    <inertial><origin xyz="0.125 0 0"/><mass value="0.5"/>
      <inertia ixx="0.0005" iyy="0.003" izz="0.003" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/><child link="link1"/><origin xyz="0 0 0.5"/><axis xyz="0 1 0"/>
    <limit lower="-3.14" upper="3.14" effort="50" velocity="10"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/><origin xyz="0.3 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.14" upper="3.14" effort="50" velocity="10"/>
  </joint>
</robot>
"""


def torques(path: Path, K: float, target: np.ndarray) -> dict:
    model = robots.load(str(path))
    stack = TaskStack(model)
    task = JointTask(model, model.joint_names, reference=Constant(target))
    stack.add(task, MPTCLaw(K=K, D=0.1 * K))
    q, v = model.q_reference.copy(), np.zeros(model.nv)
    tau = Controller(stack).compute(q, v, t=0.0).tau
    g = pin.computeGeneralizedGravity(model.model, model.model.createData(), q)
    return {"joints": list(model.joint_names), "tau": tau, "expected": g + K * (target - q)}


def run(
    K: float = 50.0, target: tuple[float, float] = (0.4, -0.3), folder: str | None = None
) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(folder or tmp)
        d.mkdir(parents=True, exist_ok=True)
        (d / "two_link.xml").write_text(MJCF)
        (d / "two_link.urdf").write_text(URDF)
        tgt = np.asarray(target, float)
        return {
            "mjcf": torques(d / "two_link.xml", K, tgt),
            "urdf": torques(d / "two_link.urdf", K, tgt),
        }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--K", type=float, default=50.0, help="joint stiffness [Nm/rad]")
    p.add_argument("--target", type=float, nargs=2, default=[0.4, -0.3], help="joint targets [rad]")
    p.add_argument(
        "--folder", default=None, help="write the model files here (default: a temp dir)"
    )
    a = p.parse_args(argv)
    for kind, r in run(a.K, tuple(a.target), a.folder).items():
        print(
            f"{kind:4s} joints {r['joints']}: tau = {np.round(r['tau'], 4).tolist()} Nm "
            f"(gravity + K e = {np.round(r['expected'], 4).tolist()})"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
