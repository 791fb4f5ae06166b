"""Joint task: any subset of actuated joints tracks joint references [rad]."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mptc.errors import TaskReferenceError
from mptc.model import RobotModel
from mptc.references import Constant, VectorReference
from mptc.tasks.base import ROWS_JOINT, RowBuffers, RowProgram, Task, checked_vector_reference


class JointTask(Task):
    """x_k = the joints' coordinates; J_k is a selection matrix, Jdot_k = 0.

    ``reference`` is a :class:`~mptc.references.VectorReference` of joint coordinates:
    angles [rad] (revolute and continuous joints), displacements [m] (prismatic); default:
    the joints' values at ``model.q_reference``. The error (eq. 7) is
    x_err = pin.difference(q, q_ref) on each joint's configuration space: x_ref - q_j for a
    revolute or prismatic joint; for a continuous joint (Pinocchio stores (cos, sin), nq 2,
    nv 1) the angle from the joint's angle to the reference, wrapped to (-pi, pi]. The index
    arithmetic is precomputed here: a tick without continuous joints is one gather.
    A posture task is a JointTask over all actuated joints (see :func:`PostureTask`).
    """

    def __init__(
        self,
        model: RobotModel,
        joints: list[str],
        reference: VectorReference | None = None,
        name: str = "joints",
    ) -> None:
        if isinstance(joints, np.ndarray):  # an array of names: a list of them too
            joints = joints.tolist()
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
        self._units = model.joint_units(self.joints)
        # continuous joints among them: rows, and the q index of their (cos, sin) pairs
        self._cont = np.flatnonzero(model.joint_continuous(self.joints))
        self._cos = self.q_idx[self._cont]
        self._sin = self._cos + 1
        self.J = np.zeros((self.dim, model.nv))
        self.J[np.arange(self.dim), self.v_idx] = 1.0
        self.Jdot = np.zeros_like(self.J)
        self.set_reference(
            reference
            if reference is not None
            else Constant(model.joint_positions(model.q_reference)[self.v_idx - model.n_base])
        )

    def set_reference(self, reference: object) -> None:
        self.reference = checked_vector_reference(self.name, reference, self.dim)

    def compiled_rows(self) -> RowProgram:
        cont = np.zeros(self.dim, dtype=bool)
        cont[self._cont] = True
        return RowProgram(
            ROWS_JOINT, tuple(range(self.dim)), q_idx=tuple(self.q_idx.tolist()),
            v_idx=tuple(self.v_idx.tolist()), continuous=tuple(cont.tolist()),
        )  # fmt: skip

    def reference_pieces(self, t: float) -> Sequence[np.ndarray]:
        return self.reference(t)

    def write_rows(self, model: RobotModel, t: float, out: RowBuffers) -> None:
        x_ref, xd_ref, xdd_ref = self.reference(t)
        q = model.q
        x_err = x_ref - q[self.q_idx]
        c = self._cont
        if c.size:  # pin.difference on the circle: the wrapped angle to the reference
            d = x_ref[c] - np.arctan2(q[self._sin], q[self._cos])
            x_err[c] = np.arctan2(np.sin(d), np.cos(d))
        out.add(x_err, xd_ref, xdd_ref, self.J, self.Jdot)

    def positions(self, model: RobotModel, q: np.ndarray) -> np.ndarray:
        """The task joints' coordinates [rad or m] at configuration ``q``."""
        return model.joint_positions(q)[self.v_idx - model.n_base]

    def row_labels(self) -> list[str]:
        return list(self.joints)

    def row_units(self) -> list[str]:
        return list(self._units)


def PostureTask(
    model: RobotModel, reference: VectorReference | None = None, name: str = "posture"
) -> JointTask:
    """A joint task over all actuated joints (default reference: ``model.q_reference``)."""
    return JointTask(model, model.joint_names, reference, name=name)
