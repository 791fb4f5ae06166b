"""Stack of tasks: scalar weights psi_k, the optimisation weighting W, and granularity helpers.

Weightings of the cost G = 1/2 f_err^T W f_err (eq. 34), chosen per stack:

* ``"pwow"`` (default) -- the Passivity Warranting Optimization Weight W = Lambda^-1 Psi,
  block W_k = psi_k M_k^-1 (eqs. 41, 45).
* ``"identity"`` -- W_k = psi_k I on the task forces (the paper's "arbitrary W", eq. 40).
* ``"acceleration"`` -- W_k = psi_k M_k^-2: identity weighting of the task *acceleration*
  residuals, the classic Inverse Dynamics / TSID cost.
* an SPD matrix (n_T,all x n_T,all) -- a user weighting in task-force space.

Evaluation is stacked (:meth:`TaskStack.evaluate_stacked`, :class:`StackedTerms`): the rows
of all tasks are evaluated into one set of arrays and the task-space terms of eqs. (5)-(12),
the forces of eq. (17) and the weighting are computed for all tasks at once with
block-diagonal masks, in a fixed number of numpy/LAPACK calls per tick whatever the number
of tasks. Per-task :class:`TaskTerms` are views into those arrays, built on demand.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np

from mptc import kernel
from mptc.errors import ConfigurationError, GainError
from mptc.laws import IDLaw, Law, MPTCLaw
from mptc.linalg import TASK_INERTIA_EPS, block_diag, eye
from mptc.model import DynamicsTerms, RobotModel
from mptc.tasks.base import Task, TaskEval
from mptc.taskspace import (
    StackedTaskSpace,
    TaskSpace,
    _cholesky_groups,
    block_index,
    stacked_task_space,
)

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
        self._layout: _Layout | None = None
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
            raise GainError(
                f"task {task.name!r}: weight psi must be a finite number > 0, got {weight}"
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
        """Evaluate every task, its task-space terms, law and weight at the model's state."""
        return self.evaluate_stacked(t).task_terms()

    def evaluate_stacked(self, t: float) -> StackedTerms:
        """As :meth:`evaluate`, with the rows of all tasks stacked (what the solvers use)."""
        if not self.entries:
            raise ConfigurationError("the stack has no tasks; add one with TaskStack.add(...)")
        model = self.model
        terms = model.terms
        if terms is None:
            raise ConfigurationError("call model.update(q, v) before evaluating the stack")
        return StackedTerms(self, self._current_layout(), model, terms, t)

    def _current_layout(self) -> _Layout:
        lay = self._layout
        if lay is None or not lay.matches(self):
            lay = self._layout = _Layout(self)
        return lay

    def user_weighting(self) -> np.ndarray | None:
        return self._W_user


class _Layout:
    """Per-stack constants of the stacked evaluation: row blocks, masks, block-diagonal gains.

    Rebuilt whenever an entry, its law, gain matrices (by identity) or weight, or the stack's
    weighting changes (checked every tick, ~1 us).
    """

    def __init__(self, stack: TaskStack) -> None:
        self.entries = entries = tuple(stack.entries)
        self.weighting = stack.weighting
        self.W_user = stack._W_user
        self.key = [(e, e.task, e.law, e.law.K, e.law.D, e.weight) for e in entries]
        dims = [e.task.dim for e in entries]
        n = sum(dims)
        self.n = n
        self.bounds: list[tuple[int, int]] = []
        a = 0
        for d in dims:
            self.bounds.append((a, a + d))
            a += d
        m = len(entries)
        mask = np.zeros((n, n))
        psimask = np.zeros((n, n))
        S = np.zeros((n, m))  # row -> task indicator: per-task sums as one product
        for k, ((a, b), e) in enumerate(zip(self.bounds, entries, strict=True)):
            mask[a:b, a:b] = 1.0
            psimask[a:b, a:b] = e.weight
            S[a:b, k] = 1.0
        self.mask, self.psimask, self.S = mask, psimask, S
        self.sizes = dims  # task block sizes, for the compiled kernel
        self.block_index = block_index(self.bounds)  # its packing of Li and Mk
        self.groups = _cholesky_groups(self.bounds)  # Cholesky groups of stacked_task_space
        # row i belongs to task row_task[i]: flat index of (i, row_task[i]) in an (n x m) array
        row_task = S.argmax(axis=1) if n else np.zeros(0, dtype=int)
        self.row_task_flat = np.arange(n) * m + row_task
        self.K = block_diag([e.law.K for e in entries])
        self.D = block_diag([e.law.D for e in entries])
        self.KD = np.hstack((self.K, self.D))
        self.zeros = np.zeros(n)
        self.psi = np.array([e.weight for e in entries])
        self.psi_rows = S.dot(self.psi)  # psi_k on task k's rows
        self.fast = [
            type(e.task).evaluate is type(e.task)._fast_evaluate
            and type(e.task)._append_rows is not None
            for e in entries
        ]
        self.all_fast = all(self.fast)
        self.passive_law = [isinstance(e.law, MPTCLaw) for e in entries]
        self.all_passive = all(self.passive_law)
        # ID laws with IDLaw's own desired_force: evaluated for all their rows at once
        self.id_vec = [
            not p and isinstance(e.law, IDLaw) and type(e.law).desired_force is IDLaw.desired_force
            for p, e in zip(self.passive_law, entries, strict=True)
        ]
        self.id_tasks: list[tuple[int, int, IDLaw]] = [
            (a, b, cast(IDLaw, e.law))
            for (a, b), e, iv in zip(self.bounds, entries, self.id_vec, strict=True)
            if iv
        ]
        self.other_nonpassive = [
            not p and not iv for p, iv in zip(self.passive_law, self.id_vec, strict=True)
        ]
        self.any_other_nonpassive = any(self.other_nonpassive)
        # rows of non-ID tasks (1) and of vectorised ID tasks (0)
        self.pmask = np.ones(n)
        for a, b, _ in self.id_tasks:
            self.pmask[a:b] = 0.0
        self._packed: np.ndarray | None = None  # kernel_gains(), and the ID gains it used
        self._packed_key: list[tuple[np.ndarray | None, np.ndarray | None]] | None = None
        self._id_key: list[tuple[np.ndarray | None, np.ndarray | None]] | None = None
        self._KD2: np.ndarray | None = None
        if self.W_user is not None:
            if self.W_user.shape != (n, n):
                raise GainError(f"user weighting matrix must be {n}x{n}, got {self.W_user.shape}")
            self.mode = "pwow"  # per-task blocks psi_k Li_k, as before; the solver uses W_user
        else:
            self.mode = cast(str, stack.weighting)  # a str whenever W_user is None
        self.W_const: np.ndarray | None = None
        if self.mode == "identity":
            self.W_const = psimask * eye(n)
            self.W_const.setflags(write=False)
        for arr in (
            self.mask,
            self.psimask,
            self.S,
            self.K,
            self.D,
            self.KD,
            self.zeros,
            self.psi,
            self.psi_rows,
            self.pmask,
            self.block_index,
        ):
            arr.setflags(write=False)

    def _id_gains(self) -> list[tuple[np.ndarray | None, np.ndarray | None]]:
        """(kp, kd) of each vectorised ID law, the key of the gain matrices built from them."""
        return [(law.kp, law.kd) for (_, _, law) in self.id_tasks]

    def mixed_gains(self) -> np.ndarray:
        """[[K | D] with the vectorised ID rows zeroed; [P_ID | D_ID] on those rows, zeros
        elsewhere] (2n x 2n), for :class:`StackedTerms`; rebuilt when an ID law's kp or kd is
        replaced (e.g. by IDLaw.match_gains)."""
        key = self._id_gains()
        if not _same_gains(key, self._id_key):
            n = self.n
            G = np.zeros((2 * n, 2 * n))
            G[:n] = self.KD
            for (a, b, _), (kp, kd) in zip(self.id_tasks, key, strict=True):
                G[a:b] = 0.0
                G[n + a : n + b, a:b] = kp
                G[n + a : n + b, n + a : n + b] = kd
            G.setflags(write=False)
            self._id_key, self._KD2 = key, G
            return G
        assert self._KD2 is not None  # set together with _id_key
        return self._KD2

    def kernel_gains(self) -> np.ndarray | None:
        """The compiled kernel's gains (see mptc._kernel.stacked_terms): per task block the
        row-major [K_k | D_k], or [kp | kd] for a vectorised ID law, packed; rebuilt when an
        ID law's kp or kd is replaced. None while an ID law's gains still have to be matched
        to its task inertia (its first tick, which takes the numpy path)."""
        if self._packed is not None and not self.id_tasks:
            return self._packed  # no ID law: nothing can change (checked every tick)
        key = self._id_gains()
        if self._packed is not None and _same_gains(key, self._packed_key):
            return self._packed
        if any(kp is None or kd is None for kp, kd in key):
            return None
        id_gains = {a: g for (a, _, _), g in zip(self.id_tasks, key, strict=True)}
        parts = []
        for a, b in self.bounds:
            A, B = id_gains.get(a, (self.K[a:b, a:b], self.D[a:b, a:b]))
            parts.append(np.hstack((cast(np.ndarray, A), cast(np.ndarray, B))).ravel())
        packed = np.concatenate(parts) if parts else np.zeros(0)
        packed.setflags(write=False)
        self._packed, self._packed_key = packed, key
        return packed

    def matches(self, stack: TaskStack) -> bool:
        entries = stack.entries
        key = self.key
        if (
            len(entries) != len(key)
            or stack.weighting is not self.weighting
            or stack._W_user is not self.W_user
        ):
            return False
        for e, k in zip(entries, key):  # noqa: B905 (same lengths, checked above)
            law = e.law
            if (
                e is not k[0]
                or e.task is not k[1]
                or law is not k[2]
                or law.K is not k[3]
                or law.D is not k[4]
                or e.weight != k[5]
            ):
                return False
        return True


def _same_gains(
    key: list[tuple[np.ndarray | None, np.ndarray | None]],
    old: list[tuple[np.ndarray | None, np.ndarray | None]] | None,
) -> bool:
    """True when ``key`` holds the very gain arrays of ``old`` (by identity: a law's kp or kd
    is replaced, never written in place)."""
    return old is not None and all(
        kp is kp0 and kd is kd0 for (kp, kd), (kp0, kd0) in zip(key, old, strict=True)
    )


class StackedTerms:
    """One tick of the whole stack, the rows of all tasks stacked in entry order.

    Stacked task quantities: ``x_err, xd_err, xd_ref, xdd_ref`` (n_T,all), ``J, Jdot``
    (n_T,all x nv); task-space terms ``ts`` (:class:`mptc.taskspace.StackedTaskSpace`);
    ``f_passive`` (eq. 17 with each task's impedance), ``f_des`` (each law's desired
    force), ``W`` (block-diagonal weighting, see :class:`TaskStack`). :meth:`task_terms`
    gives the per-task :class:`TaskTerms` (views into these arrays, built on first use).
    Every array is allocated for this tick and never written again, so a result kept from
    an earlier tick stays valid (the identity weighting's W is a shared read-only constant).
    """

    def __init__(
        self, stack: TaskStack, lay: _Layout, model: RobotModel, terms: DynamicsTerms, t: float
    ) -> None:
        self.entries = entries = lay.entries
        self.layout = lay
        self.terms = terms
        v = model.v
        n = lay.n
        # pieces in row order; a placeholder for xd_err keeps [x_err | xd_err] contiguous
        xs: list[np.ndarray] = []
        xds: list[np.ndarray] = []
        xdds: list[np.ndarray] = []
        Js: list[np.ndarray] = []
        Jds: list[np.ndarray] = []
        evs: list[TaskEval | None] = [None] * len(entries)
        if lay.all_fast:
            for e in entries:
                e.task._append_rows(model, t, xs, xds, xdds, Js, Jds)  # type: ignore[misc]
        else:
            for k, (e, fast) in enumerate(zip(entries, lay.fast, strict=True)):
                if fast:
                    e.task._append_rows(model, t, xs, xds, xdds, Js, Jds)  # type: ignore[misc]
                else:
                    ev = evs[k] = e.task.evaluate(model, t)
                    xs.append(ev.x_err)
                    xds.append(ev.xd_ref)
                    xdds.append(ev.xdd_ref)
                    Js.append(ev.J)
                    Jds.append(ev.Jdot)
        self._evs = evs
        xs.append(lay.zeros)
        # [x_err | xd_err | xd_ref | xdd_ref] (into a new array: faster than letting numpy size it)
        buf = np.concatenate(xs + xds + xdds, out=np.empty(4 * n))
        JJ = np.concatenate(Js + Jds)  # [J; Jdot]
        self.x_err = buf[:n]
        self.xd_err = xd = buf[n : 2 * n]
        self.xd_ref = xd_ref = buf[2 * n : 3 * n]
        self.xdd_ref = xdd_ref = buf[3 * n :]
        self.J = J = JJ[:n]
        self.Jdot = JJ[n:]
        np.subtract(xd_ref, J.dot(v), out=xd)  # eq. (7)
        if not lay.all_fast:
            for (a, b), ev_k in zip(lay.bounds, evs, strict=True):
                if ev_k is not None:
                    xd[a:b] = ev_k.xd_err
        self._xs2 = xs2 = buf[: 2 * n]
        # the compiled kernel does what follows (task-space terms and f_des) in one call; it
        # returns None when a task block needs damping, which the numpy path below does
        kern = kernel.stacked_terms
        out = None
        if kern is not None:
            gains = lay.kernel_gains()
            if gains is not None:
                out = kern(
                    terms.Minv, terms.C, terms.tau_g, v, JJ, buf, lay.sizes, gains, lay.pmask,
                    TASK_INERTIA_EPS,
                )  # fmt: skip
        if out is not None:
            JMinv, Li, Mk, T, Qv, self._Ttau_g, self._base, self._y, f, Lc = out
            self.ts = StackedTaskSpace.from_parts(
                JMinv, Li, Mk, lay.block_index, T, Qv, terms.C, self.Jdot, [False] * len(entries),
                lay.bounds, Lc,
            )  # fmt: skip
            # f is eq. (17) on every row whose law is not a vectorised ID law, eq. (52) on those
            self._f_passive = None if lay.id_tasks else f
            self.f_des = f if lay.id_tasks or lay.all_passive else f.copy()
        else:
            self._numpy_forces(lay, terms, J, v, xd, xs2, xdd_ref)
        if lay.any_other_nonpassive:
            ts, f_des = self.ts, self.f_des
            for k, (e, other) in enumerate(zip(entries, lay.other_nonpassive, strict=True)):
                if other:
                    a, b = lay.bounds[k]
                    f_des[a:b] = e.law.desired_force(ts.block(k), self.task_eval(k), terms)
        self._W: np.ndarray | None = None
        self._task_terms: list[TaskTerms] | None = None

    @property
    def W(self) -> np.ndarray:
        """The block-diagonal weighting of the stack's mode (see :class:`TaskStack`), formed
        on first access (the compiled PWOW QP cost does not need it)."""
        W = self._W
        if W is None:
            lay = self.layout
            if lay.mode == "pwow":
                W = self.ts.Li * lay.psimask
            elif lay.mode == "identity":
                W = cast(np.ndarray, lay.W_const)
            else:
                W = self.ts.Li.dot(self.ts.Li) * lay.psimask
            self._W = W
        return W

    def _numpy_forces(
        self,
        lay: _Layout,
        terms: DynamicsTerms,
        J: np.ndarray,
        v: np.ndarray,
        xd: np.ndarray,
        xs2: np.ndarray,
        xdd_ref: np.ndarray,
    ) -> None:
        """Task-space terms and f_des with numpy (the reference the kernel is tested against)."""
        n = lay.n
        self.ts = ts = stacked_task_space(
            terms.Minv, terms.C, J, self.Jdot, v, lay.bounds, lay.mask, groups=lay.groups
        )
        # eq. (17) for all tasks: T tau_g + Mk (Qv + xdd_ref) + (Ck + D) xd_err + K x_err,
        # with K x_err + D xd_err = [K | D] [x_err; xd_err] in one product. Only the diagonal
        # blocks of Ck = Mk Q T^T act: C_k xd_k = M_k y_k with y_k = Q_k (T_k^T xd_k), all
        # T_k^T xd_k in one product (column k: task k's rows of xd), so
        # Mk (Qv + xdd_ref) + C xd = Mk (Qv + xdd_ref + y) (Mk is block diagonal).
        T = ts.T
        self._Ttau_g = Ttau_g = T.dot(terms.tau_g)
        self._base = base = ts.Qv + xdd_ref
        y = ts.Q_dot(T.T.dot(lay.S * xd[:, None])).ravel().take(lay.row_task_flat)
        self._y = y
        if lay.all_passive:
            f = lay.KD.dot(xs2)
            f += Ttau_g
            f += ts.Mk.dot(base + y)
            self._f_passive = self.f_des = f
        else:
            self._f_passive = None
            if lay.id_tasks:
                # ID rows, eq. (52) as a force: T tau_g + Mk (Qv + xdd_ref + D_ID xd_err +
                # P_ID x_err); the other rows as above, in the same products
                for a, b, law in lay.id_tasks:
                    if law.kp is None or law.kd is None:
                        law.match_gains(ts.Li[a:b, a:b])
                g2 = lay.mixed_gains().dot(xs2)
                z = y * lay.pmask
                z += base
                z += g2[n:]
                f_des = g2[:n]
                f_des += Ttau_g
                f_des += ts.Mk.dot(z)
            else:
                f_des = self.f_passive.copy()
            self.f_des = f_des

    @property
    def T(self) -> np.ndarray:
        """Stacked T of eq. (21)."""
        return self.ts.T

    @property
    def f_passive(self) -> np.ndarray:
        """Eq. (17) with each task's impedance, all rows (``f_des`` itself when every law is
        MPTC; otherwise computed on first access)."""
        f = self._f_passive
        if f is None:
            f = self.layout.KD.dot(self._xs2)
            f += self._Ttau_g
            f += self.ts.Mk.dot(self._base + self._y)
            self._f_passive = f
        return f

    def task_eval(self, k: int) -> TaskEval:
        """Task k's :class:`TaskEval` (the task's own for tasks without a fast path)."""
        ev = self._evs[k]
        if ev is None:
            a, b = self.layout.bounds[k]
            ev = self._evs[k] = TaskEval(
                self.x_err[a:b],
                self.xd_err[a:b],
                self.xd_ref[a:b],
                self.xdd_ref[a:b],
                self.J[a:b],
                self.Jdot[a:b],
            )
        return ev

    def task_terms(self) -> list[TaskTerms]:
        """The per-task :class:`TaskTerms` of this tick (built once; views into the stacked
        arrays)."""
        out = self._task_terms
        if out is None:
            ts, W = self.ts, self.W
            out = []
            for k, (e, (a, b)) in enumerate(zip(self.entries, self.layout.bounds, strict=True)):
                out.append(
                    TaskTerms(
                        e,
                        self.task_eval(k),
                        ts.block(k),
                        self.f_des[a:b],
                        self.f_passive[a:b],
                        W[a:b, a:b],
                    )
                )
            self._task_terms = out
        return out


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
        return TaskEval(
            *(
                np.concatenate([getattr(e, f) for e in evs])
                for f in ("x_err", "xd_err", "xd_ref", "xdd_ref", "J", "Jdot")
            )
        )

    def row_labels(self) -> list[str]:
        return [lab for t in self.tasks for lab in t.row_labels()]


class RowTask(Task):
    """One row of another task (FD-PTC); the parent is evaluated once per state and time."""

    def __init__(self, parent: Task, row: int) -> None:
        self.parent, self.row = parent, row
        label = parent.row_labels()[row]
        # joint rows are labelled by joint name: prefix the task so rows of tasks that share
        # joints (e.g. a joint subset and a posture task) stay distinct
        self.name = label if label.startswith(f"{parent.name}.") else f"{parent.name}.{label}"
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
                law = IDLaw(
                    K[i, i],
                    D[i, i],
                    None if kp is None else kp[i, i],
                    None if kd is None else kd[i, i],
                )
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
