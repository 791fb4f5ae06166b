"""Stack of tasks: scalar weights psi_k, the optimisation weighting W, and granularity helpers.

Weightings of the cost G = 1/2 f_err^T W f_err (eq. 34), chosen per stack:

* ``"pwow"`` (default) -- the Passivity Warranting Optimization Weight W = Lambda^-1 Psi,
  block W_k = psi_k M_k^-1 (eqs. 41, 45).
* ``"identity"`` -- W_k = psi_k I on the task forces (the paper's "arbitrary W", eq. 40).
* ``"acceleration"`` -- W_k = psi_k M_k^-2: identity weighting of the task *acceleration*
  residuals, the classic Inverse Dynamics / TSID cost.
* an SPD matrix (n_T,all x n_T,all) -- a user weighting in task-force space.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mptc.errors import ConfigurationError, GainError
from mptc.laws import IDLaw, Law, MPTCLaw, passive_force
from mptc.linalg import block_diag
from mptc.model import RobotModel
from mptc.tasks.base import Task, TaskEval
from mptc.taskspace import TaskSpace, task_space

WEIGHTINGS = ("pwow", "identity", "acceleration")


@dataclass
class StackEntry:
    """One task of the stack with its law and weight psi_k > 0."""

    task: Task
    law: Law
    weight: float = 1.0


@dataclass
class TaskTerms:
    """Everything the solver and the Lyapunov monitor need of one task at one tick."""

    entry: StackEntry
    ev: TaskEval
    ts: TaskSpace
    f_des: np.ndarray  # the law's desired task force
    f_passive: np.ndarray  # eq. (17) with the task impedance (equals f_des for MPTC)
    W: np.ndarray  # the block of the weighting matrix (task-force space)


class TaskStack:
    """An ordered set of tasks, each with a law and a weight, and the stack's weighting."""

    def __init__(self, model: RobotModel, weighting: str | np.ndarray = "pwow") -> None:
        self.model = model
        self.entries: list[StackEntry] = []
        self.weighting = weighting
        self._W_user: np.ndarray | None = None
        if isinstance(weighting, str):
            if weighting not in WEIGHTINGS:
                raise ConfigurationError(
                    f"unknown weighting {weighting!r}; use one of {', '.join(WEIGHTINGS)} or an SPD matrix"
                )
        else:
            self._W_user = np.asarray(weighting, dtype=float)

    def add(self, task: Task, law: Law, weight: float = 1.0) -> StackEntry:
        """Add a task with its law and weight psi_k (> 0). Returns the entry."""
        if any(e.task.name == task.name for e in self.entries):
            raise ConfigurationError(f"a task named {task.name!r} is already in the stack")
        if not (np.isfinite(weight) and weight > 0):
            raise GainError(f"task {task.name!r}: weight psi must be a finite number > 0, got {weight}")
        law.bind(task.dim, task.name)
        entry = StackEntry(task, law, float(weight))
        self.entries.append(entry)
        return entry

    def entry(self, name: str) -> StackEntry:
        """The entry of the task called ``name``."""
        for e in self.entries:
            if e.task.name == name:
                return e
        raise ConfigurationError(
            f"no task named {name!r} in the stack; tasks are: {[e.task.name for e in self.entries]}"
        )

    @property
    def dim(self) -> int:
        """n_T,all: total number of task rows."""
        return sum(e.task.dim for e in self.entries)

    def evaluate(self, t: float) -> list[TaskTerms]:
        """Evaluate every task, its task-space terms, law and weight at the model's state."""
        if not self.entries:
            raise ConfigurationError("the stack has no tasks; add one with TaskStack.add(...)")
        model = self.model
        terms = model.terms
        if terms is None:
            raise ConfigurationError("call model.update(q, v) before evaluating the stack")
        v = model.v
        Cv = terms.C @ v
        out: list[TaskTerms] = []
        for e in self.entries:
            ev = e.task.evaluate(model, t)
            ts = task_space(terms, ev.J, ev.Jdot, v, Cv)
            law = e.law
            f_pass = passive_force(law.K, law.D, ts, ev, terms)
            f_des = f_pass if isinstance(law, MPTCLaw) else law.desired_force(ts, ev, terms)
            out.append(TaskTerms(e, ev, ts, f_des, f_pass, self._weight_block(e.weight, ts)))
        if self._W_user is not None:
            n = sum(tt.ev.J.shape[0] for tt in out)
            if self._W_user.shape != (n, n):
                raise GainError(f"user weighting matrix must be {n}x{n}, got {self._W_user.shape}")
        return out

    def _weight_block(self, psi: float, ts: TaskSpace) -> np.ndarray:
        if self.weighting == "pwow" or self._W_user is not None:
            return psi * ts.Li  # the user matrix replaces these blocks in the solver
        if self.weighting == "identity":
            return psi * np.eye(ts.Li.shape[0])
        return psi * (ts.Li @ ts.Li)

    def user_weighting(self) -> np.ndarray | None:
        return self._W_user


def stacked(terms: list[TaskTerms]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(T, f_des, W) of the whole stack: eqs. (21), (22) and the block-diagonal weighting."""
    T = np.vstack([tt.ts.T for tt in terms])
    f = np.concatenate([tt.f_des for tt in terms])
    W = block_diag([tt.W for tt in terms])
    return T, f, W


# --------------------------------------------------------------------- granularity (Sec. IV-C)
class MergedTask(Task):
    """Several tasks stacked into one (their rows in order): the building block of FC-PTC."""

    def __init__(self, tasks: list[Task], name: str = "merged") -> None:
        self.tasks = list(tasks)
        self.name = name
        self.dim = sum(t.dim for t in tasks)

    def evaluate(self, model: RobotModel, t: float) -> TaskEval:
        evs = [task.evaluate(model, t) for task in self.tasks]
        return TaskEval(*(np.concatenate([getattr(e, f) for e in evs]) for f in
                          ("x_err", "xd_err", "xd_ref", "xdd_ref", "J", "Jdot")))

    def row_labels(self) -> list[str]:
        return [lab for t in self.tasks for lab in t.row_labels()]


class RowTask(Task):
    """One row of another task (FD-PTC); the parent is evaluated once per state and time."""

    def __init__(self, parent: Task, row: int) -> None:
        self.parent, self.row = parent, row
        self.name = parent.row_labels()[row]
        self.dim = 1
        self._cache: tuple[object, float, TaskEval] | None = None

    def evaluate(self, model: RobotModel, t: float) -> TaskEval:
        c = self._cache
        if c is None or c[0] is not model.terms or c[1] != t:
            c = (model.terms, t, self.parent.evaluate(model, t))
            self._cache = c
        ev, r = c[2], slice(self.row, self.row + 1)
        return TaskEval(ev.x_err[r], ev.xd_err[r], ev.xd_ref[r], ev.xdd_ref[r], ev.J[r], ev.Jdot[r])


def fully_coupled(stack: TaskStack, name: str = "pdplus") -> TaskStack:
    """FC-PTC: all tasks of ``stack`` merged into one MPTC task with block-diagonal K and D.

    With a square, invertible stacked Jacobian this is PD+ control (Sec. IV-B); with more
    rows than DoF the task inertia is a pseudo-inverse and tau = J^T f_des.
    """
    tasks = [e.task for e in stack.entries]
    K = block_diag([e.law.K for e in stack.entries])
    D = block_diag([e.law.D for e in stack.entries])
    out = TaskStack(stack.model, stack.weighting if isinstance(stack.weighting, str) else "pwow")
    out.add(MergedTask(tasks, name=name), MPTCLaw(K, D), 1.0)
    return out


def fully_decoupled(stack: TaskStack) -> TaskStack:
    """FD-PTC: every row of every task becomes its own task (diagonal K and D required)."""
    out = TaskStack(stack.model, stack.weighting)
    for e in stack.entries:
        K, D = e.law.K, e.law.D
        if np.count_nonzero(K - np.diag(np.diag(K))) or np.count_nonzero(D - np.diag(np.diag(D))):
            raise ConfigurationError(
                f"task {e.task.name!r}: FD-PTC needs diagonal K and D (rows are decoupled)"
            )
        for i in range(e.task.dim):
            law: Law
            if isinstance(e.law, IDLaw):
                kp, kd = e.law.kp, e.law.kd
                law = IDLaw(K[i, i], D[i, i], None if kp is None else kp[i, i],
                            None if kd is None else kd[i, i])
            else:
                law = MPTCLaw(K[i, i], D[i, i])
            out.add(RowTask(e.task, i), law, e.weight)
    return out


def with_law(stack: TaskStack, kind: str) -> TaskStack:
    """A copy of ``stack`` with every task's law replaced by ``kind`` ("mptc" or "id"),
    keeping each task's impedance (K, D) and weight."""
    out = TaskStack(stack.model, stack.weighting)
    for e in stack.entries:
        law: Law = MPTCLaw(e.law.K, e.law.D) if kind == "mptc" else IDLaw(e.law.K, e.law.D)
        out.add(e.task, law, e.weight)
    return out
