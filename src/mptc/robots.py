"""Named robots: models from example-robot-data, reduced models, and user URDF/MJCF files.

Built-in names (:func:`names`):

* ``talos`` -- PAL Talos, ``talos_reduced.urdf``, free-flyer base, nq 39 / nv 38, 90.3 kg,
  reference posture ``half_sitting`` from ``talos.srdf``.
* ``talos_legs`` -- ``talos`` with torso, arms, grippers and head locked at half_sitting (nv 18).
* ``talos_left_leg`` -- the stand-in for the paper's TORO leg: ``talos_reduced.urdf`` with a
  *fixed* base at ``base_link`` (the pelvis), every joint except ``leg_left_1_joint`` ...
  ``leg_left_6_joint`` locked at half_sitting (so the leg hangs from a fixed pelvis), 6 DoF;
  the sole frame is ``left_sole_link``. Joint order: hip yaw, hip roll, hip pitch, knee,
  ankle pitch, ankle roll.
* ``panda`` -- Franka Panda arm, ``panda.urdf``, fixed base, fingers locked (7 DoF),
  reference posture ``default`` from ``panda.srdf``; hand frame ``panda_hand``.
* ``ur5`` -- Universal Robots UR5, ``ur5_robot.urdf``, fixed base (6 DoF); tool frame ``tool0``.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from functools import cache
from pathlib import Path

import numpy as np
import pinocchio as pin

from mptc.errors import MissingExtraError, UnknownRobotError
from mptc.extras import ROBOT_DATA
from mptc.model import RobotModel


@cache
def robots_dir() -> Path:
    """Folder of example-robot-data's robot files (env ``EXAMPLE_ROBOT_DATA_DIR`` overrides);
    MissingExtraError (the ``robots`` extra) when they are not installed."""
    env = os.environ.get("EXAMPLE_ROBOT_DATA_DIR")
    candidates = [Path(env)] if env else []
    for entry in sys.path:
        candidates.append(Path(entry) / "cmeel.prefix" / "share" / "example-robot-data" / "robots")
    candidates.append(Path(sys.prefix) / "share" / "example-robot-data" / "robots")
    for c in candidates:
        if (c / "talos_data").is_dir():
            return c
    raise MissingExtraError(
        ROBOT_DATA, "robots", "or set EXAMPLE_ROBOT_DATA_DIR to the folder that holds talos_data/"
    )


def _load_urdf(rel_urdf: str, floating: bool, name: str) -> pin.Model:
    path = robots_dir() / rel_urdf
    model = (
        pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
        if floating
        else pin.buildModelFromUrdf(str(path))
    )
    model.name = name
    return model


def _reference(model: pin.Model, rel_srdf: str, key: str) -> np.ndarray:
    pin.loadReferenceConfigurations(model, str(robots_dir() / rel_srdf), False)
    return np.array(model.referenceConfigurations[key], dtype=float)


_TALOS_URDF = "talos_data/robots/talos_reduced.urdf"
_TALOS_SRDF = "talos_data/srdf/talos.srdf"


def _talos() -> RobotModel:
    model = _load_urdf(_TALOS_URDF, True, "talos")
    q0 = _reference(model, _TALOS_SRDF, "half_sitting")
    return RobotModel(
        model,
        name="talos",
        floating_base=True,
        q_reference=q0,
        source=str(robots_dir() / _TALOS_URDF),
    )


def _talos_legs() -> RobotModel:
    full = _talos()
    legs = [n for n in full.joint_names if n.startswith("leg_")]
    return full.reduced(legs, name="talos_legs")


def _talos_left_leg() -> RobotModel:
    model = _load_urdf(_TALOS_URDF, False, "talos_fixed")
    q_full = _reference(_load_urdf(_TALOS_URDF, True, "talos"), _TALOS_SRDF, "half_sitting")
    fixed = RobotModel(
        model,
        name="talos_fixed",
        floating_base=False,
        q_reference=q_full[7:],
        source=str(robots_dir() / _TALOS_URDF),
    )
    return fixed.reduced([f"leg_left_{i}_joint" for i in range(1, 7)], name="talos_left_leg")


def _panda() -> RobotModel:
    model = _load_urdf("panda_description/urdf/panda.urdf", False, "panda")
    q0 = _reference(model, "panda_description/srdf/panda.srdf", "default")
    full = RobotModel(
        model,
        name="panda",
        q_reference=q0,
        source=str(robots_dir() / "panda_description/urdf/panda.urdf"),
    )
    arm = [n for n in full.joint_names if "finger" not in n]
    return full.reduced(arm, name="panda")


def _ur5() -> RobotModel:
    rel = "ur_description/urdf/ur5_robot.urdf"
    model = _load_urdf(rel, False, "ur5")
    q0 = np.array([0.0, -1.2, 1.5, -0.3, 1.57, 0.0])  # elbow-up, away from singularities
    return RobotModel(model, name="ur5", q_reference=q0, source=str(robots_dir() / rel))


_BUILTIN: dict[str, tuple[Callable[[], RobotModel], str]] = {
    "talos": (_talos, "PAL Talos humanoid, floating base, nv 38"),
    "talos_legs": (_talos_legs, "Talos with upper body locked, floating base, nv 18"),
    "talos_left_leg": (
        _talos_left_leg,
        "Talos left leg fixed at the pelvis, 6 DoF (paper's TORO leg)",
    ),
    "panda": (_panda, "Franka Panda arm, fingers locked, 7 DoF"),
    "ur5": (_ur5, "Universal Robots UR5, 6 DoF"),
}


def names() -> dict[str, str]:
    """Built-in robot names and one-line descriptions."""
    return {k: d for k, (_, d) in _BUILTIN.items()}


def load(name_or_path: str, *, floating_base: bool = False) -> RobotModel:
    """A built-in robot by name, or a user robot from a ``.urdf`` / ``.xml`` (MJCF) path.

    Raises UnknownRobotError listing the built-in names when ``name_or_path`` is neither.
    """
    entry = _BUILTIN.get(name_or_path)
    if entry is not None:
        return entry[0]()
    path = Path(name_or_path)
    if path.suffix.lower() == ".urdf" and path.is_file():
        return RobotModel.from_urdf(str(path), floating_base=floating_base, name=path.stem)
    if path.suffix.lower() in (".xml", ".mjcf") and path.is_file():
        return RobotModel.from_mjcf(str(path), floating_base=floating_base, name=path.stem)
    raise UnknownRobotError(
        f"unknown robot {name_or_path!r}: use one of {', '.join(_BUILTIN)}, "
        "or the path of an existing .urdf or MJCF .xml file"
    )
