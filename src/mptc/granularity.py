"""Granularity of the stack (paper Sec. IV-C): FC-PTC (all tasks one) ... FD-PTC (every row one).

:func:`fully_coupled` merges every task into one MPTC task (PD+ control for a square,
invertible stacked Jacobian, Sec. IV-B); :func:`fully_decoupled` makes every row its own task;
:func:`with_law` swaps every task's law keeping its impedance. All three keep the stack's
weighting, a user matrix included (the rows keep their order).
"""

from __future__ import annotations

import numpy as np

from mptc.errors import ConfigurationError
from mptc.laws import IDLaw, Law, MPTCLaw
from mptc.linalg import block_diag
from mptc.model import RobotModel
from mptc.stack import TaskStack
from mptc.tasks.base import RowBuffers, Task


def _check_not_empty(stack: TaskStack, what: str) -> None:
    if not isinstance(stack, TaskStack):
        raise ConfigurationError(
            f"{what}(stack): stack must be a TaskStack, got {type(stack).__name__}"
        )
    if not stack.entries:
        raise ConfigurationError(
            f"{what}(stack): the stack has no tasks; add them with TaskStack.add(...) first"
        )


class MergedTask(Task):
    """Several tasks stacked into one (their rows in order): the building block of FC-PTC."""

    def __init__(self, tasks: list[Task], name: str = "merged") -> None:
        self.tasks = list(tasks)
        self.name = name
        self.dim = sum(t.dim for t in tasks)

    def write_rows(self, model: RobotModel, t: float, out: RowBuffers) -> None:
        for task in self.tasks:
            task.write_rows(model, t, out)

    def row_labels(self) -> list[str]:
        return [lab for t in self.tasks for lab in t.row_labels()]

    def row_units(self) -> list[str]:
        return [u for t in self.tasks for u in t.row_units()]


class ParentRows:
    """A task's rows, evaluated once per state and time and shared by its :class:`RowTask`
    s (FD-PTC would otherwise evaluate a task once per row)."""

    def __init__(self, task: Task) -> None:
        self.task = task
        self._key: tuple[object, float] | None = None
        self._rows: tuple[np.ndarray, ...] = ()

    def rows(self, model: RobotModel, t: float) -> tuple[np.ndarray, ...]:
        """(x_err, xd_ref, xdd_ref, J, Jdot) of the task at the model's state and ``t``."""
        key = self._key
        if key is None or key[0] is not model.terms or key[1] != t:
            buffers = RowBuffers()
            self.task.write_rows(model, t, buffers)
            self._rows = buffers.concatenated()
            self._key = (model.terms, t)
        return self._rows


class RowTask(Task):
    """One row of another task (FD-PTC); the parent is evaluated once per state and time
    (through a :class:`ParentRows` shared by its rows)."""

    def __init__(self, parent: Task, row: int, shared: ParentRows | None = None) -> None:
        self.parent, self.row = parent, row
        if shared is not None and shared.task is not parent:
            raise ConfigurationError(f"RowTask: shared rows belong to {shared.task.name!r}")
        self.shared = shared or ParentRows(parent)
        label = parent.row_labels()[row]
        # joint rows are labelled by joint name: prefix the task so rows of tasks that share
        # joints (e.g. a joint subset and a posture task) stay distinct
        self.name = label if label.startswith(f"{parent.name}.") else f"{parent.name}.{label}"
        self.dim = 1

    def write_rows(self, model: RobotModel, t: float, out: RowBuffers) -> None:
        r = slice(self.row, self.row + 1)
        x, xd_ref, xdd_ref, J, Jdot = self.shared.rows(model, t)
        out.add(x[r], xd_ref[r], xdd_ref[r], J[r], Jdot[r])

    def row_labels(self) -> list[str]:
        return [self.name]

    def row_units(self) -> list[str]:
        return [self.parent.row_units()[self.row]]

    def set_reference(self, reference: object) -> None:
        raise ConfigurationError(
            f"task {self.name!r} is one row of {self.parent.name!r}: set the parent's reference"
        )


def fully_coupled(stack: TaskStack, name: str = "pdplus") -> TaskStack:
    """FC-PTC: all tasks of ``stack`` merged into one MPTC task with block-diagonal K and D.

    With a square, invertible stacked Jacobian this is PD+ control (Sec. IV-B); with more
    rows than DoF the task inertia is a pseudo-inverse and tau = J^T f_des.
    """
    _check_not_empty(stack, "fully_coupled")
    tasks = [e.task for e in stack.entries]
    K = block_diag([e.law.K for e in stack.entries])
    D = block_diag([e.law.D for e in stack.entries])
    out = TaskStack(stack.model, stack.weighting_object)
    out.add(MergedTask(tasks, name=name), MPTCLaw(K, D), 1.0)
    return out


def fully_decoupled(stack: TaskStack) -> TaskStack:
    """FD-PTC: every row of every task becomes its own task (diagonal K and D required)."""
    _check_not_empty(stack, "fully_decoupled")
    out = TaskStack(stack.model, stack.weighting_object)
    for e in stack.entries:
        K, D = e.law.K, e.law.D
        if np.count_nonzero(K - np.diag(np.diag(K))) or np.count_nonzero(D - np.diag(np.diag(D))):
            raise ConfigurationError(
                f"task {e.task.name!r}: FD-PTC needs diagonal K and D (rows are decoupled)"
            )
        shared = ParentRows(e.task)
        for i in range(e.task.dim):
            law: Law
            if isinstance(e.law, IDLaw):
                kp, kd = e.law.kp, e.law.kd
                law = IDLaw(
                    K[i, i],
                    D[i, i],
                    None if kp is None else kp[i, i],
                    None if kd is None else kd[i, i],
                )
            else:
                law = MPTCLaw(K[i, i], D[i, i])
            out.add(RowTask(e.task, i, shared), law, e.weight)
    return out


def with_law(stack: TaskStack, kind: str) -> TaskStack:
    """A copy of ``stack`` with every task's law replaced by ``kind`` ("mptc" or "id"),
    keeping each task's impedance (K, D) and weight."""
    _check_not_empty(stack, "with_law")
    if kind not in ("mptc", "id"):
        raise ConfigurationError(f"unknown law {kind!r}; use 'mptc' or 'id'")
    out = TaskStack(stack.model, stack.weighting_object)
    for e in stack.entries:
        law: Law = MPTCLaw(e.law.K, e.law.D) if kind == "mptc" else IDLaw(e.law.K, e.law.D)
        out.add(e.task, law, e.weight)
    return out
