"""What the robot-file benches share (floating_starters, wild_robots, walk_armature_limits):
the metrics.json keys of their rows and the URDF -> MJCF conversion by MuJoCo.

The conversion: MuJoCo reads the robot's URDF (mptc's own reader, ``parse_source``: package
paths resolved), a free joint is put on the root body, bodies without an inertial get a tiny
one (Pinocchio needs one), ``MjSpec.to_xml`` writes the file (meshes referenced where
example-robot-data has them, so it stays a few kB); optionally a default joint ``armature``
and a keyframe ``stand`` (joint angles by name, the others 0, the base 1 m up).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

#: the metrics.json keys every robot-file bench row shows (a stand: fell, tracking, limits)
METRIC_KEYS = (
    "fell",
    "diverged",
    "qp_failures",
    "max_com_error_m",
    "max_torque_over_limit_Nm",
    "max_joint_limit_violation_rad",
)


def write_mjcf(
    robot: Any,
    path: Path,
    *,
    keyframe: dict[str, float] | None = None,
    armature: float | None = None,
) -> Path:
    """The URDF robot ``robot`` (an :class:`mptc.model.RobotModel` read from a URDF) as the
    MJCF file ``path`` (module docstring); returns ``path``."""
    from mptc.sim.mujoco_source import parse_source

    spec, _, _ = parse_source(robot, True)
    spec.worldbody.first_body().add_freejoint().name = "floating_base"
    spec.compile()
    root = ET.fromstring(spec.to_xml())
    for body in root.iter("body"):
        if body.find("inertial") is None:  # Pinocchio needs an inertial on every body
            body.insert(
                0, ET.Element("inertial", pos="0 0 0", mass="1e-4", diaginertia="1e-8 1e-8 1e-8")
            )
    joints = []
    for joint in root.iter("joint"):
        if joint.get("type") == "free":  # robots.file_base looks for <freejoint>
            joint.tag = "freejoint"
            joint.attrib.pop("type")
        else:
            joints.append(str(joint.get("name")))
    if armature is not None:
        default = ET.Element("default")
        ET.SubElement(default, "joint", armature=str(armature))
        root.insert(0, default)
    if keyframe:
        qpos = [0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0] + [keyframe.get(j, 0.0) for j in joints]
        key = ET.SubElement(ET.SubElement(root, "keyframe"), "key", name="stand")
        key.set("qpos", " ".join(f"{x:g}" for x in qpos))
    path.write_text(ET.tostring(root, encoding="unicode"))
    return path
