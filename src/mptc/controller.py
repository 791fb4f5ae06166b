"""Controller: the control tick from state to torques, stage by stage.

    terms  = model.update(q, v)                 M, C, tau_g, frames          (model)
    st     = stack.evaluate_stacked(t)          rows, task space, law forces (tasks, laws)
    sol    = solver.solve(st, terms, t)         eq. (36) or the QP of eq. (50) (weighting, solver)
    result = ControlResult(...)                 tau, tau_j, wrenches, status; Lyapunov on access

On the compiled backend the first two stages share one call: ``DynamicsPass.update_with_rows``
returns the terms and the built-in tasks' rows, which ``evaluate_stacked`` takes as ``rows``.

One :class:`Controller` takes any solver: :class:`~mptc.solvers.PinvSolver` (fully actuated,
the default for a fixed base) or :class:`~mptc.solvers.QPSolver` (torques and contact
wrenches within limits; :class:`QPController` is the shorthand), and one backend for its
dense stages, chosen when it is made (:mod:`mptc.backends`: "compiled" or "numpy").

Threads. No tick uses more than one BLAS thread: the tick's matrices are too small for threads
to help, and beside another busy process a threaded pool made it 20x slower. A numpy-backend
tick, and a compiled one with a matrix of 64 rows or columns or more, runs with each BLAS pool
of the process at one thread (:data:`mptc.threads.one_blas_thread`), restored when the tick
returns; a smaller compiled tick makes only calls that OpenBLAS runs on one thread by its own
rule, and skips the switch, which costs more than it saves (:func:`mptc.threads.needs_limit`).
The user's own thread setting is left as it was outside the tick.
"""

from __future__ import annotations

import contextlib
import math
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from mptc import backends, lyapunov
from mptc.contacts import Contact
from mptc.errors import SolverError, StateError
from mptc.lyapunov import LyapunovSample
from mptc.model import DynamicsTerms
from mptc.solvers.pinv import PinvSolver, tradeoff_matrix
from mptc.solvers.qp import QPSolver
from mptc.solvers.solution import Solution
from mptc.stack import StackedTerms, TaskStack, TaskTerms
from mptc.threads import needs_limit, one_blas_thread

if TYPE_CHECKING:
    from mptc.layout import StackLayout
    from mptc.model import RobotModel

#: the context of a tick that needs no BLAS limit (:func:`mptc.threads.needs_limit`)
_NO_LIMIT = contextlib.nullcontext()


class Solver(Protocol):
    """What the controller needs of a solver."""

    contacts: list

    def solve(self, st: StackedTerms, terms: DynamicsTerms, t: float) -> Solution: ...


class ControlResult:
    """What one tick produced.

    ``t`` [s]; ``tau`` (nv) generalized force [N, Nm]; ``tau_j`` (n_act) joint torques;
    ``wrenches`` contact wrenches (contact frames, order of ``contacts``); ``status`` "ok" or
    what the solver commanded instead; ``regularization`` rho of the pseudo-inverse (0 when
    the tasks cover all DoF); ``solution`` the solver's :class:`~mptc.solvers.Solution`;
    ``stacked_terms`` the stack's rows of this tick. ``tasks`` (per-task views) and
    ``lyapunov`` (eqs. 26-30 for ``tau``) are formed on first access.
    """

    __slots__ = (
        "t",
        "tau",
        "tau_j",
        "wrenches",
        "status",
        "regularization",
        "solution",
        "stacked_terms",
        "contacts",
        "_tasks",
        "_lyapunov",
        "_tau_cmd",
    )

    def __init__(
        self, t: float, solution: Solution, stacked_terms: StackedTerms, contacts: list
    ) -> None:
        self.t = t
        self.tau, self.tau_j, self.wrenches = solution.tau, solution.tau_j, solution.wrenches
        self.status, self.regularization = solution.status, solution.regularization
        self.solution = solution
        self.stacked_terms = stacked_terms
        self.contacts = contacts
        self._tasks: list[TaskTerms] | None = None
        self._lyapunov: LyapunovSample | None = None
        # the torque the Lyapunov sample is of (tau may be edited in place by the caller)
        self._tau_cmd = solution.tau.copy()

    @property
    def tasks(self) -> list[TaskTerms]:
        if self._tasks is None:
            self._tasks = self.stacked_terms.task_terms()
        return self._tasks

    @property
    def lyapunov(self) -> LyapunovSample:
        if self._lyapunov is None:
            self._lyapunov = lyapunov.commanded(self.stacked_terms, self._tau_cmd)
        return self._lyapunov

    def stacked(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(T, f_des, W) of eqs. (21), (22), (41); W is the weighting the solver used."""
        st = self.stacked_terms
        return st.T, st.f_des, np.array(st.W, dtype=float)

    def tradeoff_matrix(self) -> np.ndarray:
        """E_T of eq. (37)."""
        T, _, W = self.stacked()
        return tradeoff_matrix(T, W, self.regularization)

    def task(self, name: str) -> TaskTerms:
        for tt in self.tasks:
            if tt.entry.task.name == name:
                return tt
        raise KeyError(name)

    def __repr__(self) -> str:
        names = ", ".join(e.task.name for e in self.stacked_terms.entries)
        return (
            f"ControlResult(t={self.t!r}, tau={self.tau!r}, status={self.status!r}, "
            f"regularization={self.regularization!r}, tasks=[{names}])"
        )


#: the QP controller's result is the same type
QPControlResult = ControlResult


class Controller:
    """A stack solved by a solver (default: the weighted pseudo-inverse, eq. 36).

    ``backend``: "compiled", "numpy", a :class:`mptc.backends.Backend`, or None (the compiled
    one when built, unless ``MPTC_KERNEL=0``); fixed for the controller's life
    (:attr:`backend`). Both give the same torques to round-off.
    """

    def __init__(
        self,
        stack: TaskStack,
        solver: Solver | None = None,
        *,
        backend: str | backends.Backend | None = None,
    ) -> None:
        self.stack = stack
        self.model = stack.model
        self.solver: Solver = solver if solver is not None else PinvSolver(stack.model)
        #: the :class:`mptc.backends.Backend` every tick of this controller runs on
        self.backend: backends.Backend = backends.get(backend)
        #: the backend's model stage (None: ``model.update``)
        self.dynamics_pass = self.backend.dynamics_pass(self.model)
        self._limit_key: tuple = ()
        self._limit = True

    def _needs_blas_limit(self, lay: StackLayout) -> bool:
        """Whether this tick runs inside :data:`mptc.threads.one_blas_thread`
        (:func:`mptc.threads.needs_limit`; decided once per layout and contact set)."""
        contacts = self.solver.contacts
        key = (lay, len(contacts), len(one_blas_thread.pools))
        if key != self._limit_key:
            dim = _largest_dimension(lay, self.model, self.solver)
            self._limit = needs_limit(dim, self.backend is backends.NUMPY)
            self._limit_key = key
        return self._limit

    @property
    def contacts(self) -> list[Contact]:
        return self.solver.contacts

    def compute(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> ControlResult:
        """Torques for state (q, v) at time t [s]. Raises before returning non-finite torque."""
        if type(t) is not float or not math.isfinite(t):
            t = _check_time(t)
        dyn = self.dynamics_pass
        lay = self.stack.layout()
        with one_blas_thread if self._needs_blas_limit(lay) else _NO_LIMIT:
            if dyn is None:
                terms, rows = self.model.update(q, v), None
            else:  # the model stage and the built-in tasks' rows in one compiled call
                terms, rows = dyn.update_with_rows(q, v, lay, t)
            st = self.stack.evaluate_stacked(t, self.backend, rows)
            sol = self.solver.solve(st, terms, t)
            if dyn is not None:
                dyn.after_tick()
        tau = sol.tau
        # the sum is NaN/inf if any entry is (or on overflow: then check exactly)
        if not math.isfinite(sum(tau.tolist())) and not np.isfinite(tau).all():
            raise SolverError(f"t={t:.4f}s: the stack produced non-finite torques {tau.tolist()}")
        return ControlResult(t, sol, st, self.solver.contacts)


def _largest_dimension(lay: StackLayout, model: RobotModel, solver: Solver) -> int:
    """The largest matrix dimension of a tick (task rows, nv, QP variables, inequality rows)."""
    contacts = solver.contacts
    n_u = getattr(solver, "n_u", model.nv)  # the QP's variables; the pseudo-inverse's: tau
    rows = model.n_act + sum(c.constraints(1.0)[0].shape[0] for c in contacts)
    return max(lay.n, model.nv, n_u, rows)


def _check_time(t: object) -> float:
    """``t`` as a finite float [s], else StateError naming the argument."""
    if isinstance(t, np.ndarray) and t.ndim == 0:  # np.array(0.5): a numpy scalar too
        t = t.item()
    ok = isinstance(t, (int, float, np.integer, np.floating)) and not isinstance(
        t, (bool, np.bool_)
    )
    if not ok or not math.isfinite(float(t)):  # type: ignore[arg-type]
        raise StateError(
            f"Controller.compute: t must be a finite time in seconds (a float), got {t!r}"
        )
    return float(t)  # type: ignore[arg-type]


class QPController(Controller):
    """Shorthand for ``Controller(stack, QPSolver(stack.model, contacts, ...))``: the QP of
    eq. (50) over joint torques and contact wrenches (see :mod:`mptc.solvers.qp`)."""

    def __init__(
        self,
        stack: TaskStack,
        contacts: list[Contact],
        *,
        tick_backend: str | backends.Backend | None = None,
        **options: Any,
    ) -> None:
        """``options``: those of :class:`~mptc.solvers.QPSolver` (backend -- the QP solver,
        daqp or proxqp --, torque_limits, rigid_contacts, eps, warm_start); ``tick_backend``
        the controller's ``backend`` ("compiled" | "numpy", see :class:`Controller`)."""
        self.qp = QPSolver(stack.model, contacts, **options)
        super().__init__(stack, self.qp, backend=tick_backend)


__all__ = ["Controller", "ControlResult", "QPController", "QPControlResult", "Solver"]
