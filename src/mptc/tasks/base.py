"""Task interface: a task knows geometry and its reference, nothing about gains or weights."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from mptc.errors import TaskReferenceError
from mptc.model import RobotModel
from mptc.references import VectorReference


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
    """A task: coordinates x_k(q) with Jacobian J_k (eq. 4) and a reference trajectory."""

    name: str
    dim: int

    #: Optional fast path used by :class:`mptc.stack.TaskStack`: a task class may define
    #: ``_append_rows(model, t, x_err, xd_ref, xdd_ref, J, Jdot)`` that appends to those lists
    #: the pieces (in row order) of exactly what its ``evaluate`` returns, the stack then
    #: computing xd_err = xd_ref - J v (eq. 7) for all rows at once. ``_fast_evaluate`` names
    #: the ``evaluate`` it mirrors: a subclass overriding ``evaluate`` falls back to it.
    _append_rows: Callable[..., None] | None = None
    _fast_evaluate: Callable[..., TaskEval] | None = None

    @abstractmethod
    def evaluate(self, model: RobotModel, t: float) -> TaskEval:
        """Error, Jacobian and Jdot at the state of the last ``model.update`` and time t."""

    def set_reference(self, reference: object) -> None:  # pragma: no cover - overridden
        raise NotImplementedError(f"{type(self).__name__} has no settable reference")

    def row_labels(self) -> list[str]:
        """Names of the task coordinates, for logs and plots."""
        return [f"{self.name}[{i}]" for i in range(self.dim)]
