"""Sections ``robot`` and ``initial_state``: the controller's robot model (the only time a
scenario's robot description is parsed; simulators copy it) and the initial state."""

from __future__ import annotations

import numpy as np

from mptc import robots
from mptc.model import RobotModel
from mptc.scenarios import schema as S
from mptc.scenarios.common import at_key, sized


def build_robot(robot: str, file: str) -> RobotModel:
    """The robot of key ``robot``: a built-in name or a URDF / MJCF path (:func:`robots.load`);
    a robot that cannot be loaded is a ScenarioError at key ``robot``."""
    with at_key(file, "robot"):
        return robots.load(robot)


def build_initial_state(
    spec: S.InitialState, model: RobotModel, file: str
) -> tuple[np.ndarray, np.ndarray]:
    """(q0, v0) of key ``initial_state``: ``q`` the reference posture or nq numbers, plus
    ``q_offset`` [rad] (per joint name, or n_act numbers in joint order), ``v`` nv numbers
    (default zero) [rad/s, m/s]."""
    if spec.q == "reference":
        q = model.q_reference.copy()
    else:
        q = sized(spec.q, model.nq, file, "initial_state.q")
    if isinstance(spec.q_offset, dict):
        for joint, dq in spec.q_offset.items():
            with at_key(file, f"initial_state.q_offset.{joint}"):
                q[model.joint_q_index(joint)] += dq
    elif spec.q_offset is not None:
        qi, _ = model.joint_indices(model.joint_names)
        q[qi] += sized(spec.q_offset, model.n_act, file, "initial_state.q_offset")
    v = np.zeros(model.nv) if spec.v is None else sized(spec.v, model.nv, file, "initial_state.v")
    return q, v
