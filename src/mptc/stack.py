"""Stack of tasks: entries (task, law, weight psi_k), the weighting, and one tick's stacked rows.

One tick of :meth:`TaskStack.evaluate_stacked`, stage by stage (docs/architecture.md):

1. rows      -- every task writes its rows (:meth:`mptc.tasks.base.Task.write_rows`); the stack
               stacks them and forms xd_err = xdot_ref - J v (eq. 7) for all rows at once;
2. task space -- J M^-1, M_k, T_k, Q_k v, T_k tau_g, C_k xd_err (eqs. 5-12) of all rows
               (:mod:`mptc.taskspace`, or the compiled kernel);
3. laws      -- each law class computes the desired forces of the rows of all its tasks
               (:meth:`mptc.laws.Law.desired_forces`; the kernel evaluates the laws that
               state a :attr:`~mptc.laws.Law.compiled_form` in the same call as stage 2).

The weighting (:mod:`mptc.weighting`) is chosen once, when the stack is made. The result,
:class:`StackedTerms`, has public fields the solvers and the Lyapunov monitor read.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from mptc import backends
from mptc.errors import ConfigurationError, GainError
from mptc.formulation import TickState
from mptc.laws import Law, passive_force
from mptc.layout import StackLayout
from mptc.linalg import TASK_INERTIA_EPS
from mptc.model import DynamicsTerms, RobotModel
from mptc.tasks.base import RowBuffers, Task, TaskEval
from mptc.taskspace import StackedTaskSpace, TaskSpace, stacked_task_space
from mptc.weighting import MatrixWeighting, Weighting, make_weighting

if TYPE_CHECKING:
    from mptc.dynamics import TickRows


@dataclass
class StackEntry:
    """One task of the stack with its law and weight psi_k > 0."""

    task: Task
    law: Law
    weight: float = 1.0


@dataclass
class TaskTerms:
    """One task's view of a tick (views into :class:`StackedTerms`' arrays)."""

    entry: StackEntry
    ev: TaskEval
    ts: TaskSpace
    f_des: np.ndarray  # the law's desired task force
    f_passive: np.ndarray  # eq. (17) with the task impedance (equals f_des for MPTC)
    W: np.ndarray  # the block of the weighting matrix (task-force space)


class TaskStack:
    """An ordered set of tasks, each with a law and a weight, and the stack's weighting.

    ``weighting``: "pwow" (default), "identity", "acceleration", an SPD matrix over all
    task rows, or a :class:`mptc.weighting.Weighting` (see :mod:`mptc.weighting`).
    """

    def __init__(self, model: RobotModel, weighting: str | np.ndarray | Weighting = "pwow") -> None:
        self.model = model
        self.entries: list[StackEntry] = []
        #: the :class:`~mptc.weighting.Weighting` object, chosen once
        self.weighting_object: Weighting = make_weighting(weighting)
        self._layout: StackLayout | None = None

    @property
    def weighting(self) -> str | np.ndarray:
        """The weighting's name, or the user matrix."""
        w = self.weighting_object
        return w.W if isinstance(w, MatrixWeighting) else w.name

    def add(self, task: Task, law: Law, weight: float = 1.0) -> StackEntry:
        """Add a task with its law and weight psi_k (> 0). Returns the entry."""
        if isinstance(weight, np.ndarray) and weight.ndim == 0:  # a numpy scalar too
            weight = weight.item()
        if not isinstance(task, Task):
            raise ConfigurationError(
                f"TaskStack.add: task must be an mptc Task (JointTask, CartesianTask, ...), "
                f"got {type(task).__name__}"
            )
        if isinstance(weight, (bool, np.bool_)) or not isinstance(
            weight, (int, float, np.integer, np.floating)
        ):
            raise GainError(
                f"task {task.name!r}: weight psi must be a finite number > 0 (int or float), "
                f"got {weight!r} ({type(weight).__name__})"
            )
        if any(e.task.name == task.name for e in self.entries):
            raise ConfigurationError(f"a task named {task.name!r} is already in the stack")
        if not (np.isfinite(weight) and weight > 0):
            raise GainError(
                f"task {task.name!r}: weight psi must be a finite number > 0, got {weight}"
            )
        if not isinstance(law, Law):
            raise ConfigurationError(
                f"task {task.name!r}: law must be an mptc.laws.Law (MPTCLaw, IDLaw, ...), "
                f"got {type(law).__name__}"
            )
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
        """Every task's terms at the model's state (views of :meth:`evaluate_stacked`)."""
        return self.evaluate_stacked(t).task_terms()

    def evaluate_stacked(
        self,
        t: float,
        backend: str | backends.Backend | None = None,
        rows: TickRows | None = None,
    ) -> StackedTerms:
        """The stacked rows, task-space terms and desired forces at the model's state (the
        stages of the module docstring), stages 2 and 3 on ``backend`` (a name or a
        :class:`mptc.backends.Backend`; None: :func:`mptc.backends.default_name`). ``rows``:
        stage 1 as the compiled pass wrote it this tick, for ``self.layout()``
        (:meth:`mptc.dynamics.DynamicsPass.update_with_rows`). Laws that need the first state (ID gain
        matching) are completed on the way (:meth:`prepare_laws`)."""
        # rows of this tick carry the layout they were written for (stack.layout() then);
        # layout() refuses a stack without tasks
        lay = rows.layout if rows is not None else self.layout()
        terms = self.model.terms
        if terms is None:
            raise ConfigurationError("call model.update(q, v) before evaluating the stack")
        if not lay.prepared:
            self.prepare_laws(t)
            lay.prepared = True
        return StackedTerms(lay, self.model, terms, t, backend=backends.get(backend), rows=rows)

    def prepare_laws(self, t: float = 0.0) -> list[str]:
        """Complete the laws that need a state (IDLaw without kp, kd: gain matching, see
        :mod:`mptc.laws`) at the model's current state; returns the names of their tasks.
        Called by the first tick; call it yourself to read the matched gains before."""
        todo = [e for e in self.entries if e.law.needs_state]
        if todo:
            lay = self.layout()
            st = StackedTerms(
                lay, self.model, self.model.terms, t, laws=False, backend=backends.NUMPY
            )
            for (a, b), e in zip(lay.bounds, self.entries, strict=True):
                if e.law.needs_state:
                    e.law.prepare(st.ts.Li[a:b, a:b])
        return [e.task.name for e in todo]

    def layout(self) -> StackLayout:
        """The stack's constants for the current entries (rebuilt when they change);
        ConfigurationError for a stack without tasks."""
        lay = self._layout
        if lay is None or not lay.matches(self):
            if not self.entries:
                raise ConfigurationError("the stack has no tasks; add one with TaskStack.add(...)")
            lay = self._layout = StackLayout(self)
        return lay


def _written_rows(lay: StackLayout, model: RobotModel, t: float) -> tuple[np.ndarray, np.ndarray]:
    """Stage 1 by every task's ``write_rows``: [x_err | zeros | xd_ref | xdd_ref], [J; Jdot]."""
    rb = RowBuffers()
    for e in lay.entries:
        e.task.write_rows(model, t, rb)
    xs = rb.x_err
    xs.append(lay.zeros)  # the place of xd_err
    buf = np.concatenate(xs + rb.xd_ref + rb.xdd_ref, out=np.empty(4 * lay.n))
    return buf, np.concatenate(rb.J + rb.Jdot)


def _write_missing_rows(
    lay: StackLayout,
    model: RobotModel,
    t: float,
    written: tuple[bool, ...],
    buf: np.ndarray,
    JJ: np.ndarray,
) -> None:
    """``write_rows`` of the tasks whose rows the compiled pass did not write, into place."""
    n = lay.n
    for (a, b), e, done in zip(lay.bounds, lay.entries, written, strict=True):
        if done:
            continue
        rb = RowBuffers()
        e.task.write_rows(model, t, rb)
        x, xd_ref, xdd_ref, J, Jdot = rb.concatenated()
        buf[a:b], buf[2 * n + a : 2 * n + b], buf[3 * n + a : 3 * n + b] = x, xd_ref, xdd_ref
        JJ[a:b], JJ[n + a : n + b] = J, Jdot


class StackedTerms:
    """One tick of the whole stack, the rows of all tasks stacked in entry order.

    Public fields: ``x_err, xd_err, xd_ref, xdd_ref`` (n_T,all), ``J, Jdot`` (n_T,all x nv)
    (eq. 7); ``ts`` (:class:`mptc.taskspace.StackedTaskSpace`, eqs. 5-12); ``f_des`` (each
    law's desired force); ``f_passive`` (eq. 17 with each task's impedance, for the
    Lyapunov monitor); ``layout`` (:class:`mptc.layout.StackLayout`: row blocks ``bounds``,
    ``sizes``, block-diagonal impedances ``K, D``, weights ``psi``, ``psi_rows``, ``psi_mask``,
    the row-to-task indicator ``S``, the ``weighting``); ``backend`` (the
    :class:`mptc.backends.Backend` the tick ran on: later stages, the QP cost, use it too);
    :meth:`task_terms` gives per-task views. Every array is
    allocated for this tick and never written again, so a kept result stays valid.
    """

    def __init__(
        self,
        lay: StackLayout,
        model: RobotModel,
        terms: DynamicsTerms | None,
        t: float,
        *,
        laws: bool = True,
        backend: backends.Backend = backends.NUMPY,
        rows: TickRows | None = None,
    ) -> None:
        assert terms is not None
        self.backend = backend
        self.layout = lay
        self.entries = lay.entries
        self.terms = terms
        self.t = t
        #: the tick's state (q, v, t, terms), copied once: the solvers read it, not the model
        self.state = TickState.of(model.q, model.v, t, terms)
        n = lay.n
        v = self.state.v
        # stage 1: rows, into [x_err | xd_err | xd_ref | xdd_ref] and [J; Jdot]
        if rows is None:
            buf, JJ = _written_rows(lay, model, t)
        else:  # the compiled pass wrote the built-in tasks' rows; the others write theirs
            buf, JJ = rows.buf, rows.JJ
            _write_missing_rows(lay, model, t, rows.written, buf, JJ)
        self.x_err = buf[:n]
        self.xd_err = xd = buf[n : 2 * n]
        self.xd_ref = xd_ref = buf[2 * n : 3 * n]
        self.xdd_ref = buf[3 * n :]
        self.J = J = JJ[:n]
        self.Jdot = JJ[n:]
        np.subtract(xd_ref, J.dot(v), out=xd)  # eq. (7)
        self._xs2 = buf[: 2 * n]
        self._f_passive: np.ndarray | None = None
        self._W: np.ndarray | None = None
        self._task_terms: list[TaskTerms] | None = None
        # stages 2 and 3: compiled (both in one call) or numpy
        f = self._compiled(lay, terms, v, JJ, buf) if laws else None
        if f is None:
            self.ts = stacked_task_space(
                terms.Minv, terms.C, J, self.Jdot, v, lay.bounds, lay.mask, terms.tau_g, xd,
                groups=lay.groups_chol,
            )  # fmt: skip
            if not laws:
                self.f_des = lay.zeros
                return
            f = np.empty(n)
            for g in lay.law_groups:
                f[g.rows] = g.law_class.desired_forces(g.law_rows(self))
        else:
            for g in lay.uncompiled:
                f[g.rows] = g.law_class.desired_forces(g.law_rows(self))
        self.f_des = f
        if lay.all_passive:
            self._f_passive = f

    def _compiled(
        self, lay: StackLayout, terms: DynamicsTerms, v: np.ndarray, JJ: np.ndarray, buf: np.ndarray
    ) -> np.ndarray | None:
        """Stages 2 and 3 on the tick's backend; None when it has no compiled form (numpy) or
        a task block needs damping (the numpy stages run then)."""
        if self.backend is backends.NUMPY:
            return None
        gains = lay.kernel_gains()
        out = self.backend.stacked_terms(
            terms.Minv, terms.C, terms.tau_g, v, JJ, buf, lay.sizes, gains[0], gains[1],
            TASK_INERTIA_EPS,
        )  # fmt: skip
        if out is None:
            return None
        JMinv, Li, Mk, T, Qv, T_tau_g, _, y, f, Lc = out
        self.ts = StackedTaskSpace.from_parts(
            JMinv, Li, Mk, lay.block_index, T, Qv, T_tau_g, y, terms.C, self.Jdot,
            [False] * len(lay.entries), lay.bounds, Lc,
        )  # fmt: skip
        return f

    # ---------------------------------------------------------------- public views
    @property
    def T(self) -> np.ndarray:
        """Stacked T of eq. (21)."""
        return self.ts.T

    @property
    def W(self) -> np.ndarray:
        """The weighting matrix of this tick (formed on first access)."""
        W = self._W
        if W is None:
            W = self._W = self.layout.weighting.matrix(self)
        return W

    @property
    def f_passive(self) -> np.ndarray:
        """Eq. (17) with each task's impedance, all rows (``f_des`` itself when every law is
        MPTC; otherwise computed on first access by :func:`mptc.laws.passive_force`)."""
        f = self._f_passive
        if f is None:
            f = self._f_passive = passive_force(self.layout.impedance.law_rows(self))
        return f

    def task_eval(self, k: int) -> TaskEval:
        """Task k's :class:`TaskEval` (views into the stacked arrays)."""
        a, b = self.layout.bounds[k]
        return TaskEval(
            self.x_err[a:b], self.xd_err[a:b], self.xd_ref[a:b], self.xdd_ref[a:b],
            self.J[a:b], self.Jdot[a:b],
        )  # fmt: skip

    def task_terms(self) -> list[TaskTerms]:
        """The per-task :class:`TaskTerms` of this tick (built once; views)."""
        out = self._task_terms
        if out is None:
            ts, W, f_p = self.ts, self.W, self.f_passive
            out = []
            for k, (e, (a, b)) in enumerate(zip(self.entries, self.layout.bounds, strict=True)):
                out.append(
                    TaskTerms(
                        e, self.task_eval(k), ts.block(k), self.f_des[a:b], f_p[a:b], W[a:b, a:b]
                    )
                )
            self._task_terms = out
        return out
