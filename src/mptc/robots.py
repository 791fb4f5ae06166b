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

Floating-base robots of example-robot-data (reference posture standing, the base raised or
lowered so that the feet touch z = 0: soles at z = 0, ball feet's lowest point at z = 0):

* ``g1`` -- Unitree G1, ``g1_29dof_rev_1_0.urdf``, nv 35, 33.3 kg; the SRDF has no posture:
  :data:`G1_STANDING` (knees bent 0.6 rad, feet flat). No sole frame: the sole is 0.035 m
  below and 0.035 m in front of ``left_ankle_roll_link`` / ``right_ankle_roll_link``
  (:data:`G1_SOLE_OFFSET`, the four collision spheres of each foot).
* ``romeo`` -- Aldebaran Romeo, ``romeo_small.urdf``, nv 37, 40.5 kg, ``half_sitting`` of
  ``romeo_small.srdf``; soles ``l_sole`` / ``r_sole``. Its ``RShoulderYawLink`` and
  ``RElbowYawLink`` inertias are not physical (MuJoCo refuses them): the model is read
  from a copy with physical inertias (:func:`physical_inertias`, in ``~/.cache/mptc``),
  controller and plant alike.
* ``solo12`` -- ODRI Solo-12, ``solo12.urdf``, nv 18, 2.5 kg, ``standing`` of ``solo.srdf``;
  ball feet of radius :data:`BALL_FEET` ["solo12"] centred at ``FL_FOOT`` ... ``HR_FOOT``.
* ``go2`` -- Unitree Go2, ``go2.urdf``, nv 18, 16.1 kg, ``standing`` of ``go2.srdf``; ball
  feet centred at ``FL_foot`` ... ``RR_foot``.

User files: :func:`load_file` = :func:`read_file` (URDF or MJCF, fixed or floating base,
checked first by :mod:`mptc.robot_files`; an MJCF's motors give the effort limits its joints
lack) + :func:`with_reference` (an SRDF posture or an MJCF keyframe); :func:`file_base` says
which base a file itself declares.
"""

from __future__ import annotations

import math
import os
import sys
import warnings
from collections.abc import Callable, Sequence
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from mptc.errors import MissingExtraError, ModelError, UnknownRobotError
from mptc.extras import ROBOT_DATA
from mptc.model import RobotModel
from mptc.robot_files import check_mass_matrix, checked_source, massless_joints, physical_copy
from mptc.robot_files import physical_inertias as physical_inertias  # re-exported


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


#: G1 standing posture: hip pitch, knee, ankle pitch [rad] of both legs (feet flat)
G1_STANDING = {"hip_pitch": -0.3, "knee": 0.6, "ankle_pitch": -0.3}
#: G1 sole centre in ``*_ankle_roll_link`` [m] (below the four collision spheres of the foot,
#: x in [-0.05, 0.12] m, y in +-0.03 m, centres 0.03 m below the link, radius 0.005 m)
G1_SOLE_OFFSET = (0.035, 0.0, -0.035)
#: ball-foot radii [m] of the quadrupeds (their foot collision meshes: solo_foot.stl is a
#: ball of 0.016 m at the foot frame; go2's foot_convex.stl reaches 0.0229 m below it)
BALL_FEET = {"solo12": 0.016, "go2": 0.022}
QUADRUPED_FEET = {
    "solo12": ["FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"],
    "go2": ["FL_foot", "FR_foot", "RL_foot", "RR_foot"],
}


def on_ground(model: pin.Model, q: np.ndarray, points: list[tuple[str, np.ndarray]]) -> np.ndarray:
    """``q`` with the base height q[2] moved so that the lowest of ``points`` -- (frame, xyz
    [m] in the frame) -- is at z = 0 (a floating base only)."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    z = min(
        float((data.oMf[model.getFrameId(f)] * pin.SE3(np.eye(3), np.asarray(p))).translation[2])
        for f, p in points
    )
    out = np.array(q, dtype=float)
    out[2] -= z
    return out


def _floating(
    rel: str, name: str, q: np.ndarray | None, srdf: str | None = None, key: str | None = None
) -> tuple[pin.Model, np.ndarray]:
    model = _load_urdf(rel, True, name)
    if srdf is not None and key is not None:
        q = _reference(model, srdf, key)
    return model, pin.neutral(model) if q is None else q


def _g1() -> RobotModel:
    rel = "g1_description/urdf/g1_29dof_rev_1_0.urdf"
    model, q = _floating(rel, "g1", None)
    for side in ("left", "right"):
        for joint, angle in G1_STANDING.items():
            q[model.idx_qs[model.getJointId(f"{side}_{joint}_joint")]] = angle
    # elbows bent a little so that the hands hang clear of the hips
    for side in ("left", "right"):
        q[model.idx_qs[model.getJointId(f"{side}_elbow_joint")]] = 0.3
    feet = [(f"{s}_ankle_roll_link", np.array(G1_SOLE_OFFSET)) for s in ("left", "right")]
    q = on_ground(model, q, feet)
    return RobotModel(
        model, name="g1", floating_base=True, q_reference=q, source=str(robots_dir() / rel)
    )


def _physical_copy(rel: str) -> Path:
    """A copy of example-robot-data's ``rel`` with physical inertias in the cache folder
    (:func:`mptc.robot_files.physical_copy`)."""
    return physical_copy(robots_dir() / rel)


def _romeo() -> RobotModel:
    # romeo_small.urdf's RShoulderYawLink and RElbowYawLink inertias violate the triangle
    # inequality (MuJoCo refuses them): the controller and the plant both read the copy
    path = _physical_copy("romeo_description/urdf/romeo_small.urdf")
    model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    model.name = "romeo"
    q = _reference(model, "romeo_description/srdf/romeo_small.srdf", "half_sitting")
    q = on_ground(model, q, [("l_sole", np.zeros(3)), ("r_sole", np.zeros(3))])
    out = RobotModel(model, name="romeo", floating_base=True, q_reference=q, source=str(path))
    out.package_dirs = [str(robots_dir().parent.parent)]
    return out


def _quadruped(name: str, rel: str, srdf: str) -> RobotModel:
    model, q = _floating(rel, name, None, srdf, "standing")
    r = BALL_FEET[name]
    q = on_ground(model, q, [(f, np.array([0.0, 0.0, 0.0])) for f in QUADRUPED_FEET[name]])
    q[2] += r  # the foot frames are the balls' centres
    return RobotModel(
        model, name=name, floating_base=True, q_reference=q, source=str(robots_dir() / rel)
    )


def _solo12() -> RobotModel:
    return _quadruped(
        "solo12", "solo_description/robots/solo12.urdf", "solo_description/srdf/solo.srdf"
    )


def _go2() -> RobotModel:
    return _quadruped("go2", "go2_description/urdf/go2.urdf", "go2_description/srdf/go2.srdf")


_BUILTIN: dict[str, tuple[Callable[[], RobotModel], str]] = {
    "talos": (_talos, "PAL Talos humanoid, floating base, nv 38"),
    "talos_legs": (_talos_legs, "Talos with upper body locked, floating base, nv 18"),
    "talos_left_leg": (
        _talos_left_leg,
        "Talos left leg fixed at the pelvis, 6 DoF (paper's TORO leg)",
    ),
    "panda": (_panda, "Franka Panda arm, fingers locked, 7 DoF"),
    "ur5": (_ur5, "Universal Robots UR5, 6 DoF"),
    "g1": (_g1, "Unitree G1 humanoid, floating base, nv 35"),
    "romeo": (_romeo, "Aldebaran Romeo humanoid (romeo_small), floating base, nv 37"),
    "solo12": (_solo12, "ODRI Solo-12 quadruped, floating base, nv 18"),
    "go2": (_go2, "Unitree Go2 quadruped, floating base, nv 18"),
}


def names() -> dict[str, str]:
    """Built-in robot names and one-line descriptions."""
    return {k: d for k, (_, d) in _BUILTIN.items()}


#: a path starting with this folder name is read under :func:`robots_dir`
ERD_PREFIX = "example-robot-data/"


def resolve_path(path: str, relative_to: Path | None = None) -> Path:
    """The file ``path`` names: ``example-robot-data/<rel>`` under :func:`robots_dir`, an
    absolute path, or a path relative to the folder ``relative_to`` (else the working one)."""
    if path.startswith(ERD_PREFIX):
        return robots_dir() / path[len(ERD_PREFIX) :]
    p = Path(path).expanduser()
    if not p.is_absolute() and relative_to is not None:
        p = relative_to / p
    return p


def file_base(path: Path) -> str | None:
    """The base a robot file declares itself: MJCF "floating" with a free joint
    (``<freejoint>`` or ``<joint type="free">``), else "fixed" (MJCF bodies without a joint
    are welded to the world); URDF "fixed" when its root link is ``world`` joined by a
    non-floating joint, "floating" with a ``floating`` joint, else None (a URDF does not say)."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise ModelError(f"could not read robot file {path}: {exc}") from exc
    if path.suffix.lower() != ".urdf":
        free = root.iter("freejoint")
        typed = (j for j in root.iter("joint") if j.get("type") == "free")
        return (
            "floating" if next(free, None) is not None or next(typed, None) is not None else "fixed"
        )
    children = {c.get("link") for j in root.iter("joint") for c in j.findall("child")}
    roots = [lk.get("name") for lk in root.iter("link") if lk.get("name") not in children]
    if roots != ["world"]:
        return None
    kinds = {
        j.get("type")
        for j in root.iter("joint")
        for p in j.findall("parent")
        if p.get("link") == "world"
    }
    return "floating" if kinds == {"floating"} else "fixed"


def load_file(
    path: Path,
    *,
    floating_base: bool,
    srdf: Path | None = None,
    reference: str | None = None,
    name: str | None = None,
    repair_inertias: bool = False,
    mujoco: bool = False,
    lock_joints: Sequence[str] = (),
) -> RobotModel:
    """A user robot from a URDF or MJCF (``.xml`` / ``.mjcf``) file (:func:`read_file`) with
    the reference posture ``reference`` (:func:`with_reference`) and ``lock_joints`` held
    there (:func:`lock`)."""
    robot = read_file(
        path,
        floating_base=floating_base,
        name=name,
        repair_inertias=repair_inertias,
        mujoco=mujoco,
        check_mass=not lock_joints,
    )
    robot = with_reference(robot, srdf, reference)
    return lock(robot, lock_joints) if lock_joints else robot


def lock(robot: RobotModel, joints: Sequence[str]) -> RobotModel:
    """``robot`` with ``joints`` held fixed at its reference posture (Pinocchio's
    ``buildReducedModel``; the MuJoCo plant welds the same joints at the same angles): for
    joints that move no mass (fingers whose links have no <inertial>, which make the mass
    matrix singular) or that a scenario does not use. ModelError naming an unknown joint (and
    the joints there are), or a mass matrix still singular."""
    names = [str(j) for j in joints]
    unknown = [j for j in names if j not in robot._joint_v_index]
    if unknown:
        raise ModelError(
            f"{robot.name}: lock_joints names {unknown}, which are not joints of the robot "
            f"(its joints: {', '.join(robot.joint_names)})"
        )
    keep = [j for j in robot.joint_names if j not in set(names)]
    if not keep:
        raise ModelError(f"{robot.name}: lock_joints would lock every joint; keep at least one")
    out = robot.reduced(keep, name=robot.name)
    out.package_dirs = list(robot.package_dirs)
    out.locked_joints = (*robot.locked_joints, *names)
    check_mass_matrix(out.model, out.q_reference, out.joint_names, out.n_base)
    return out


def lock_massless_joints(robot: RobotModel) -> RobotModel:
    """``robot`` with the joints that move no mass locked (:func:`lock`; unchanged when there
    are none); ModelError when its mass matrix is singular all the same."""
    light = massless_joints(robot.model, robot.q_reference, robot.joint_names, robot.n_base)
    if light:
        return lock(robot, light)
    check_mass_matrix(robot.model, robot.q_reference, robot.joint_names, robot.n_base)
    return robot


def read_file(
    path: Path,
    *,
    floating_base: bool,
    name: str | None = None,
    repair_inertias: bool = False,
    mujoco: bool = False,
    check_mass: bool = True,
) -> RobotModel:
    """A user robot from a URDF or MJCF (``.xml`` / ``.mjcf``) file, with a fixed base or a
    free-flyer base (an MJCF ``<freejoint>`` is the base itself), checked first
    (:func:`mptc.robot_files.checked_source`: size, kind, masses and inertias; with
    ``repair_inertias`` a URDF's non-physical inertias are read from a repaired copy, with a
    warning naming the links; ``mujoco``: for a MuJoCo plant, which also needs the triangle
    inequality; ``check_mass``: the mass matrix must be positive definite, as it must be
    after :func:`lock`). ModelError for a file that cannot be used, saying why."""
    source, repaired = checked_source(path, repair_inertias, mujoco, floating_base)
    if repaired:
        warnings.warn(
            f"robot file {path}: inertias of {', '.join(repaired)} made physical "
            f"(robot.repair_inertias; the repaired copy is {source})",
            stacklevel=2,
        )
    stem = name or path.stem
    if path.suffix.lower() == ".urdf":
        robot = RobotModel.from_urdf(str(source), floating_base=floating_base, name=stem)
        robot.package_dirs = [str(path.parent)] if repaired else []
    else:
        robot = _mjcf(path, floating_base, stem)
    if check_mass:
        check_mass_matrix(robot.model, robot.q_reference, robot.joint_names, robot.n_base)
    return robot


def with_reference(robot: RobotModel, srdf: Path | None, reference: str | None) -> RobotModel:
    """``robot`` with the reference posture ``reference``: a posture of the ``srdf`` file
    (Pinocchio's ``loadReferenceConfigurations``), or ``"keyframe NAME"`` (no SRDF): the MJCF
    keyframe NAME's ``qpos``; unchanged when neither is given. ModelError listing the
    postures the file has for an unknown name."""
    if srdf is None and reference is None:
        return robot
    if reference is not None and reference.startswith(KEYFRAME) and srdf is None:
        q = _keyframe(robot, reference[len(KEYFRAME) :].strip())
    else:
        q = _srdf_posture(robot, srdf, reference)
    out = RobotModel(
        robot.model,
        name=robot.name,
        floating_base=robot.floating_base,
        q_reference=q,
        source=robot.source,
    )
    out.package_dirs = list(robot.package_dirs)
    return out


#: ``reference: keyframe NAME``: an MJCF keyframe as the reference posture
KEYFRAME = "keyframe "


def _srdf_posture(robot: RobotModel, srdf: Path | None, reference: str | None) -> np.ndarray:
    if srdf is None or reference is None:
        raise ModelError(
            "a reference posture needs both an SRDF file and the posture's name (or, for an "
            "MJCF file, reference: keyframe NAME)"
        )
    if not srdf.is_file():
        raise ModelError(f"SRDF file {srdf} does not exist")
    model = robot.model.copy()
    try:
        pin.loadReferenceConfigurations(model, str(srdf), False)
    except Exception as exc:  # Pinocchio raises RuntimeError / ValueError
        raise ModelError(f"could not read SRDF {srdf}: {exc}") from exc
    confs = model.referenceConfigurations
    known = [e.key() for e in confs]
    if reference not in known:
        raise ModelError(
            f"SRDF {srdf} has no reference posture {reference!r}; it has: {', '.join(known) or 'none'}"
        )
    return np.array(confs[reference], dtype=float)


def _keyframe(robot: RobotModel, key: str) -> np.ndarray:
    """The Pinocchio configuration of the MJCF keyframe ``key`` of ``robot.source`` (joints
    matched by name; a free joint's quaternion reordered to x, y, z, w)."""
    path = Path(robot.source)
    if path.suffix.lower() not in (".xml", ".mjcf"):
        raise ModelError(
            f"reference: keyframe {key}: keyframes are MJCF's; {path.name} is a URDF (use an "
            "SRDF posture: srdf + reference)"
        )
    import mujoco

    try:
        m = mujoco.MjModel.from_xml_path(str(path))
    except Exception as exc:  # noqa: BLE001 - MuJoCo raises ValueError with its message
        raise ModelError(f"MuJoCo could not read {path} for its keyframes: {exc}") from exc
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_KEY, k) or "" for k in range(m.nkey)]
    if key not in names:
        raise ModelError(
            f"{path.name} has no keyframe {key!r}; it has: {', '.join(n for n in names if n) or 'none'}"
        )
    qpos = m.key_qpos[names.index(key)]
    q = robot.q_reference.copy()
    for j in range(m.njnt):
        a = int(m.jnt_qposadr[j])
        if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE and robot.floating_base:
            q[:7] = [*qpos[a : a + 3], *qpos[a + 4 : a + 7], qpos[a + 3]]
            continue
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j)
        if name in robot.joint_names:
            i = robot.joint_q_index(name)
            if robot.continuous[robot.joint_names.index(name)]:
                q[i : i + 2] = [np.cos(qpos[a]), np.sin(qpos[a])]
            else:
                q[i] = qpos[a]
    return q


def _mjcf(path: Path, floating_base: bool, name: str) -> RobotModel:
    """An MJCF robot (:meth:`RobotModel.from_mjcf`) with what MuJoCo reads of the file and
    Pinocchio does not: with a ``<freejoint>``, the reference base pose is the file's (the
    root body's pos and orientation, MuJoCo's qpos0); the effort limits of joints without
    one come from their motors (:func:`_motor_limits`)."""
    robot = RobotModel.from_mjcf(str(path), floating_base=floating_base, name=name)
    try:
        import mujoco

        m = mujoco.MjModel.from_xml_path(str(path))
    except Exception:  # noqa: BLE001 - no MuJoCo, or it cannot read it: the plant says why
        return robot
    if robot.floating_base and file_base(path) == "floating":
        free = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
        a = int(m.jnt_qposadr[free[0]])
        x, w = m.qpos0[a : a + 7], m.qpos0[a + 3]
        robot.q_reference[:7] = [*x[:3], *x[4:7], w]  # Pinocchio: x, y, z, qx, qy, qz, qw
    limits = _motor_limits(m, robot.joint_names)
    for i, n in enumerate(robot.joint_names):
        lim = float(robot.effort_limit[i])
        if n in limits and not (math.isfinite(lim) and lim > 0):
            robot.effort_limit[i] = limits[n]
            robot.model.effortLimit[robot.joint_v_index(n)] = limits[n]  # copies keep it
    return robot


def _motor_limits(m: Any, joints: list[str]) -> dict[str, float]:
    """Joint name -> the largest torque [Nm or N] the file's actuators can apply to it:
    the joint's ``actuatorfrcrange``, else a motor's (``<motor>``: fixed gain, no bias)
    ``ctrlrange`` times gear times gain, capped by its ``forcerange``."""
    import mujoco

    out: dict[str, float] = {}
    for n in joints:
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)
        if j >= 0 and m.jnt_actfrclimited[j]:
            out[n] = float(np.abs(m.jnt_actfrcrange[j]).max())
    for a in range(m.nu):
        if m.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT:
            continue
        if m.actuator_gaintype[a] != mujoco.mjtGain.mjGAIN_FIXED or m.actuator_biastype[a]:
            continue  # a position / velocity servo: its torque depends on the state
        n = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, int(m.actuator_trnid[a, 0]))
        if n not in joints or n in out or not m.actuator_ctrllimited[a]:
            continue
        lim = float(np.abs(m.actuator_ctrlrange[a]).max())
        lim *= abs(float(m.actuator_gear[a, 0]) * float(m.actuator_gainprm[a, 0]))
        if m.actuator_forcelimited[a]:
            lim = min(lim, float(np.abs(m.actuator_forcerange[a]).max()))
        if math.isfinite(lim) and lim > 0:
            out[n] = lim
    return out


def load(
    name_or_path: str, *, floating_base: bool = False, lock_massless: bool = False
) -> RobotModel:
    """A built-in robot by name, or a user robot from a ``.urdf`` / ``.xml`` (MJCF) path;
    ``lock_massless``: a file's joints that move no mass are locked (:func:`lock_massless_joints`,
    as ``mptc new`` loads a file: its starter then says so in ``robot.lock_joints``) instead
    of refused.

    Raises UnknownRobotError listing the built-in names when ``name_or_path`` is neither (also
    when it is no text or path at all: None, a number, a list, bytes, an array).
    """
    if not isinstance(name_or_path, (str, os.PathLike)) or not isinstance(
        os.fspath(name_or_path), str
    ):
        raise UnknownRobotError(
            f"robots.load: give a built-in robot name ({', '.join(_BUILTIN)}) or the path of a "
            ".urdf or MJCF .xml file, as str or pathlib.Path; got "
            f"{type(name_or_path).__name__} {str(name_or_path)[:80]!r}"
        )
    if not isinstance(floating_base, (bool, np.bool_)):
        raise ModelError(
            f"robots.load: floating_base is True or False, got "
            f"{type(floating_base).__name__} {str(floating_base)[:80]!r}"
        )
    entry = _BUILTIN.get(name_or_path)
    if entry is not None:
        return entry[0]()
    path = Path(name_or_path)
    if path.is_file():  # read_file refuses what is not a URDF / MJCF, saying why
        # an MJCF <freejoint> is the floating base (from_mjcf), whatever floating_base says
        robot = read_file(path, floating_base=floating_base, check_mass=not lock_massless)
        return lock_massless_joints(robot) if lock_massless else robot
    raise UnknownRobotError(
        f"unknown robot {name_or_path!r}: use one of {', '.join(_BUILTIN)}, "
        "or the path of an existing .urdf or MJCF .xml file"
    )
