"""Section ``solver``: the controller that solves the stack each tick, the pseudo-inverse of
eq. (36) (``Controller``) or the QP of eq. (50) over torques and contact wrenches
(``QPController``)."""

from __future__ import annotations

import numpy as np

from mptc.contacts import Contact
from mptc.controller import Controller, QPController
from mptc.errors import ScenarioError
from mptc.model import RobotModel
from mptc.scenarios import schema as S
from mptc.scenarios.common import at_key
from mptc.solvers import JointLimits, PinvSolver
from mptc.stack import TaskStack


def build_controller(
    spec: S.SolverSpec,
    stack: TaskStack,
    contacts: list[Contact],
    model: RobotModel,
    file: str,
    dt: float = 1e-3,
) -> Controller | QPController:
    """The controller of key ``solver``: ``type`` defaults to qp with contacts or a floating
    base, else pinv; pinv with contacts is a ScenarioError at ``solver.type``. Without
    ``torque_limits`` the solvers get bounds of 1e9 Nm (none in effect). ``joint_limits``
    (default on) adds the position / velocity bounds of :class:`JointLimits` with horizon
    ``dt`` [s] (the control period) for the joints with finite limits."""
    kind = spec.type or ("qp" if contacts or model.floating_base else "pinv")
    if kind == "pinv" and contacts:
        raise ScenarioError("contacts need the QP solver: set solver.type: qp", file, "solver.type")
    with at_key(file, "solver"):
        tau_lim = None if spec.torque_limits else np.full(model.n_act, 1e9)
        jl = (
            JointLimits(model, dt, spec.max_joint_acceleration, torque_limits=tau_lim)
            if spec.joint_limits
            else None
        )
        if kind == "qp":
            return QPController(
                stack,
                contacts,
                backend=spec.backend,
                torque_limits=tau_lim,
                rigid_contacts=spec.rigid_contacts,
                warm_start=spec.warm_start,
                joint_limits=jl,
            )
        return Controller(
            stack, PinvSolver(model, torque_limits=spec.torque_limits, joint_limits=jl)
        )
