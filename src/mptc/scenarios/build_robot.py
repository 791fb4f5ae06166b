"""Sections ``robot`` and ``initial_state``: the controller's robot model (the only time a
scenario's robot description is parsed; simulators copy it) and the initial state."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from mptc import robots
from mptc.errors import ScenarioError
from mptc.model import RobotModel
from mptc.robot_files import check_robot_file
from mptc.scenarios import schema as S
from mptc.scenarios.build_contacts import lowest_contact_height
from mptc.scenarios.common import at_key, sized


def build_robot(robot: str | S.RobotFileSpec, file: str, mujoco: bool = False) -> RobotModel:
    """The robot of key ``robot``: a built-in name or a URDF / MJCF path (:func:`robots.load`;
    a relative path is read relative to the scenario file when it is there), or a mapping
    ``{file, base, srdf, reference}`` (:func:`build_robot_file`). A robot that cannot be
    loaded is a ScenarioError at key ``robot``; ``mujoco``: the plant is MuJoCo's, whose
    inertia checks the file must pass too (:func:`robots.read_file`)."""
    if isinstance(robot, S.RobotFileSpec):
        return build_robot_file(robot, file, mujoco)
    with at_key(file, "robot"):
        if robot not in robots.names():
            for path in (robots.resolve_path(robot, Path(file).parent), Path(robot)):
                if path.is_file():
                    return robots.read_file(path, floating_base=False, mujoco=mujoco)
        return robots.load(robot)


def build_robot_file(spec: S.RobotFileSpec, file: str, mujoco: bool = False) -> RobotModel:
    """A user robot file with the base ``spec.base`` (default: what the file declares, see
    :func:`robots.file_base`, else fixed). A base that contradicts the file (floating on an
    MJCF without a free joint or on a URDF anchored to ``world``; fixed on an MJCF with a
    free joint or a URDF with a ``floating`` joint) is refused at ``robot.base``."""
    folder = Path(file).parent
    path = robots.resolve_path(spec.file, folder)
    if not path.is_file():
        raise ScenarioError(
            f"robot file {path} does not exist (a relative path is read from the scenario's "
            f"folder {folder}; 'example-robot-data/...' from {_erd_hint()})",
            file,
            "robot.file",
        )
    with at_key(file, "robot.file"):
        check_robot_file(path)  # size and kind before any parser reads it
        declared = robots.file_base(path)
    if spec.base is not None and declared is not None and spec.base != declared:
        why = {
            ("floating", "fixed"): "it has no free joint (MJCF: add <freejoint/> to the root "
            "body) or its root link is 'world'",
            ("fixed", "floating"): "it has a free joint (MJCF <freejoint>, URDF 'floating')",
        }[(spec.base, declared)]
        raise ScenarioError(
            f"base: {spec.base}, but the robot file {path} has a {declared} base: {why}; "
            f"set base: {declared} or use another file",
            file,
            "robot.base",
        )
    base = spec.base or declared or "fixed"
    with at_key(file, "robot.file"):
        robot = robots.read_file(
            path,
            floating_base=base == "floating",
            repair_inertias=spec.repair_inertias,
            mujoco=mujoco,
            check_mass=not spec.lock_joints,  # after the locks (robots.lock checks it)
        )
    srdf = None if spec.srdf is None else robots.resolve_path(spec.srdf, folder)
    with at_key(file, "robot.srdf" if spec.srdf is not None else "robot.reference"):
        robot = robots.with_reference(robot, srdf, spec.reference)
    if not spec.lock_joints:
        return robot
    with at_key(file, "robot.lock_joints"):
        return robots.lock(robot, spec.lock_joints)


def _erd_hint() -> str:
    try:
        return str(robots.robots_dir())
    except Exception:  # noqa: BLE001 - only a hint in a message
        return "example-robot-data's robots folder (not installed)"


def _with_base_rpy(q: np.ndarray, rpy: list[float], model: RobotModel, file: str) -> np.ndarray:
    """``q`` with the floating base turned to roll-pitch-yaw ``rpy`` [rad] (world axes)."""
    if not model.floating_base:
        raise ScenarioError(
            "base_rpy needs a floating-base robot (it sets the base's orientation)",
            file,
            "initial_state.base_rpy",
        )
    q = q.copy()
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(*np.asarray(rpy, float))).coeffs()
    return q


def build_initial_state(
    spec: S.InitialState,
    model: RobotModel,
    file: str,
    contacts: list[S.ContactSpec] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(q0, v0) of key ``initial_state``: ``q`` the reference posture or nq numbers, plus
    ``q_offset`` [rad or m] (per joint name, or n_act numbers in joint order) applied through
    ``pin.integrate`` (a continuous joint turns by the offset on its circle), ``v`` nv numbers
    (default zero) [rad/s, m/s]; ``base_rpy`` [rad]: the floating base's orientation;
    ``on_ground``: the base height then moved so that the lowest of ``contacts`` touches
    z = 0 (:func:`lowest_contact_height`)."""
    if spec.q == "reference":
        q = model.q_reference.copy()
    else:
        q = sized(spec.q, model.nq, file, "initial_state.q")
    if isinstance(spec.q_offset, dict):
        dx = np.zeros(model.n_act)
        for joint, dq in spec.q_offset.items():
            with at_key(file, f"initial_state.q_offset.{joint}"):
                dx[model.joint_v_index(joint) - model.n_base] += dq
        q = model.integrate_joints(q, dx)
    elif spec.q_offset is not None:
        q = model.integrate_joints(
            q, sized(spec.q_offset, model.n_act, file, "initial_state.q_offset")
        )
    v = np.zeros(model.nv) if spec.v is None else sized(spec.v, model.nv, file, "initial_state.v")
    if spec.base_rpy is not None:
        q = _with_base_rpy(q, spec.base_rpy, model, file)
    if spec.on_ground:
        if not model.floating_base or not contacts:
            raise ScenarioError(
                "on_ground needs a floating-base robot with contacts (it moves the base "
                "height so that the lowest contact touches the floor)",
                file,
                "initial_state.on_ground",
            )
        q = q.copy()
        q[2] -= lowest_contact_height(contacts, model, q)
    return q, v
