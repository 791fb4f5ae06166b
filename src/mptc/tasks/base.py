"""Task interface: a task knows geometry and its reference, nothing about gains or weights.

A task writes its rows once per tick through one method, :meth:`Task.rows`: the error
x_err = x_ref - x (eq. 7), the reference velocity and acceleration, J_k and Jdot_k (eq. 4).
The stack computes xd_err = xdot_ref - J_k v (eq. 7) for all rows at once; :meth:`Task.evaluate`
does the same for one task (for users and tests), from the same :meth:`rows`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from mptc.errors import TaskReferenceError
from mptc.model import RobotModel
from mptc.references import VectorReference


class TaskRows(NamedTuple):
    """What a task writes at one state and time: x_err (dim), xd_ref (dim), xdd_ref (dim),
    J and Jdot (dim x nv), in the task's row order. Arrays may be the task's own buffers:
    readers copy what they keep."""

    x_err: np.ndarray
    xd_ref: np.ndarray
    xdd_ref: np.ndarray
    J: np.ndarray
    Jdot: np.ndarray


@dataclass
class TaskEval:
    """A task evaluated at one state and time (eqs. 4-8).

    x_err = x_ref - x, xd_err = xdot_ref - J v (eq. 7); J and Jdot are (dim, nv).
    """

    x_err: np.ndarray
    xd_err: np.ndarray
    xd_ref: np.ndarray
    xdd_ref: np.ndarray
    J: np.ndarray
    Jdot: np.ndarray


def checked_vector_reference(task: str, reference: object, size: int) -> VectorReference:
    """``reference`` if it is a VectorReference of ``size``, else TaskReferenceError."""
    if not isinstance(reference, VectorReference) or reference.size != size:
        raise TaskReferenceError(
            f"task {task!r}: reference must be a VectorReference of size {size}"
        )
    return reference


class Task(ABC):
    """A task: coordinates x_k(q) with Jacobian J_k (eq. 4) and a reference trajectory.

    A new task kind implements :meth:`rows` (and ``name``, ``dim``); nothing else in the
    package needs to know it.
    """

    name: str
    dim: int

    @abstractmethod
    def rows(self, model: RobotModel, t: float) -> TaskRows:
        """Error, references, J and Jdot at the state of the last ``model.update`` and time t."""

    def evaluate(self, model: RobotModel, t: float) -> TaskEval:
        """:meth:`rows` with xd_err = xdot_ref - J v (eq. 7), for this task alone."""
        r = self.rows(model, t)
        return TaskEval(r.x_err, r.xd_ref - r.J.dot(model.v), r.xd_ref, r.xdd_ref, r.J, r.Jdot)

    def set_reference(self, reference: object) -> None:  # pragma: no cover - overridden
        raise NotImplementedError(f"{type(self).__name__} has no settable reference")

    def row_labels(self) -> list[str]:
        """Names of the task coordinates, for logs and plots."""
        return [f"{self.name}[{i}]" for i in range(self.dim)]
