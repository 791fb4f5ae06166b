"""Joint task: any subset of actuated joints tracks joint references [rad]."""

from __future__ import annotations

import numpy as np

from mptc.errors import TaskReferenceError
from mptc.model import RobotModel
from mptc.references import Constant, VectorReference
from mptc.tasks.base import RowBuffers, Task, checked_vector_reference


class JointTask(Task):
    """x_k = q[joints]; J_k is a selection matrix, Jdot_k = 0.

    ``reference`` is a :class:`~mptc.references.VectorReference` of joint angles [rad];
    default: the joints' values in ``model.q_reference``. A posture task is a JointTask
    over all actuated joints (see :func:`PostureTask`).
    """

    def __init__(
        self,
        model: RobotModel,
        joints: list[str],
        reference: VectorReference | None = None,
        name: str = "joints",
    ) -> None:
        if isinstance(joints, str) or not all(isinstance(j, str) for j in joints or ()):
            raise TaskReferenceError(
                f"task {name!r}: joints must be a list of joint names (str), e.g. "
                f"model.joint_names, got {joints!r}"
            )
        if not joints:
            raise TaskReferenceError(f"task {name!r}: joint list is empty")
        self.name = name
        self.joints = list(joints)
        self.q_idx, self.v_idx = model.joint_indices(self.joints)
        self.dim = len(self.joints)
        self.J = np.zeros((self.dim, model.nv))
        self.J[np.arange(self.dim), self.v_idx] = 1.0
        self.Jdot = np.zeros_like(self.J)
        self.set_reference(
            reference if reference is not None else Constant(model.q_reference[self.q_idx])
        )

    def set_reference(self, reference: object) -> None:
        self.reference = checked_vector_reference(self.name, reference, self.dim)

    def write_rows(self, model: RobotModel, t: float, out: RowBuffers) -> None:
        x_ref, xd_ref, xdd_ref = self.reference(t)
        out.add(x_ref - model.q[self.q_idx], xd_ref, xdd_ref, self.J, self.Jdot)

    def row_labels(self) -> list[str]:
        return list(self.joints)


def PostureTask(
    model: RobotModel, reference: VectorReference | None = None, name: str = "posture"
) -> JointTask:
    """A joint task over all actuated joints (default reference: ``model.q_reference``)."""
    return JointTask(model, model.joint_names, reference, name=name)
