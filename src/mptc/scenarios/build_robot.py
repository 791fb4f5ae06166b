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
    ``q_offset`` [rad or m] (per joint name, or n_act numbers in joint order) applied through
    ``pin.integrate`` (a continuous joint turns by the offset on its circle), ``v`` nv numbers
    (default zero) [rad/s, m/s]."""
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
    return q, v
