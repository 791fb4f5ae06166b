"""Task interface: a task knows geometry and its reference, nothing about gains or weights.

A task writes its rows once per tick through one method, :meth:`Task.write_rows`: the error
x_err = x_ref - x (eq. 7), the reference velocity and acceleration, J_k and Jdot_k (eq. 4),
appended to the stack's :class:`RowBuffers`. The stack computes xd_err = xdot_ref - J_k v
(eq. 7) for all rows at once; :meth:`Task.evaluate` does the same for one task (for users and
tests), from the same :meth:`write_rows`.

A built-in task kind also states its rows for the compiled backend (:meth:`Task.compiled_rows`,
a :class:`RowProgram`): ``mptc._dynamics`` then writes them inside its dynamics call, from the
references the task samples in Python (:meth:`Task.reference_pieces`). ``write_rows`` stays the
readable reference; ``tests/test_compiled_rows.py`` checks both agree for every kind.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mptc.errors import TaskReferenceError
from mptc.model import RobotModel
from mptc.references import LiveTarget, VectorReference


class RowBuffers:
    """What :meth:`Task.write_rows` appends to: per field a list of pieces in row order (a
    task may append its rows in several pieces, e.g. position then orientation), each list
    concatenated by the reader. Fields: x_err, xd_ref, xdd_ref (vectors), J, Jdot (rows x nv).
    Pieces may be the task's own arrays: readers copy (concatenate) them."""

    __slots__ = ("x_err", "xd_ref", "xdd_ref", "J", "Jdot")

    def __init__(self) -> None:
        self.x_err: list[np.ndarray] = []
        self.xd_ref: list[np.ndarray] = []
        self.xdd_ref: list[np.ndarray] = []
        self.J: list[np.ndarray] = []
        self.Jdot: list[np.ndarray] = []

    def add(
        self,
        x_err: np.ndarray,
        xd_ref: np.ndarray,
        xdd_ref: np.ndarray,
        J: np.ndarray,
        Jdot: np.ndarray,
    ) -> None:
        """Append one piece of every field."""
        self.x_err.append(x_err)
        self.xd_ref.append(xd_ref)
        self.xdd_ref.append(xdd_ref)
        self.J.append(J)
        self.Jdot.append(Jdot)

    def concatenated(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(x_err, xd_ref, xdd_ref, J, Jdot), each field's pieces concatenated."""
        return (
            np.concatenate(self.x_err),
            np.concatenate(self.xd_ref),
            np.concatenate(self.xdd_ref),
            np.concatenate(self.J),
            np.concatenate(self.Jdot),
        )


#: the row kinds of :class:`RowProgram` (``mptc._dynamics``'s RowKind)
ROWS_JOINT, ROWS_FRAME, ROWS_COM, ROWS_ANGULAR_MOMENTUM = 0, 1, 2, 3


@dataclass(frozen=True)
class RowProgram:
    """How the compiled model stage writes one built-in task's rows (``mptc._dynamics``'s
    ``Dynamics.set_rows``), each kind the compiled form of its ``write_rows``:

    * ``ROWS_JOINT``: x_err = x_ref - q[q_idx] (wrapped for ``continuous`` joints, whose q_idx
      is the cos of the (cos, sin) pair), J row i = e_{v_idx[i]}, Jdot = 0;
      references (x_ref, xd_ref, xdd_ref), ``dim`` each;
    * ``ROWS_FRAME``: the ``rows`` of [p_ref - p; log3(R_ref R^T)] and of the frame's
      LOCAL_WORLD_ALIGNED J, Jdot; references (p, pd, pdd) if ``position``, then (R row-major,
      w, wd) if ``orientation``;
    * ``ROWS_COM``: the ``rows`` of c_ref - c, J_com = A_g,lin / m; references (c, cd, cdd);
    * ``ROWS_ANGULAR_MOMENTUM``: x_err = 0, xd_ref = L_ref, J = A_g,ang; references (L, Ld).
    """

    kind: int
    rows: tuple[int, ...]
    frame: int = -1
    position: bool = False
    orientation: bool = False
    q_idx: tuple[int, ...] = ()
    v_idx: tuple[int, ...] = ()
    continuous: tuple[bool, ...] = ()

    @property
    def n_refs(self) -> int:
        """How many doubles :meth:`Task.reference_pieces` gives for these rows."""
        if self.kind == ROWS_JOINT:
            return 3 * len(self.rows)
        if self.kind == ROWS_FRAME:
            return 9 * self.position + 15 * self.orientation
        return 9 if self.kind == ROWS_COM else 6

    def item(self, offset: int) -> tuple:
        """The tuple ``Dynamics.set_rows`` takes, the task's rows starting at ``offset``."""
        return (
            self.kind, offset, list(self.rows), self.frame, self.position, self.orientation,
            list(self.q_idx), list(self.v_idx), list(self.continuous),
        )  # fmt: skip


def compiled_rows_of(task: Task) -> RowProgram | None:
    """``task.compiled_rows()``, unless the class that wrote it is not the one whose
    ``write_rows`` the task runs (a subclass that rewrote ``write_rows`` alone keeps its own
    rows on every backend)."""
    mro = type(task).__mro__
    rows_owner = next(c for c in mro if "write_rows" in c.__dict__)
    program_owner = next(c for c in mro if "compiled_rows" in c.__dict__)
    return task.compiled_rows() if rows_owner is program_owner else None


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

    A new task kind implements :meth:`write_rows` (and ``name``, ``dim``); nothing else in
    the package needs to know it.
    """

    name: str
    dim: int

    @abstractmethod
    def write_rows(self, model: RobotModel, t: float, out: RowBuffers) -> None:
        """Append the task's error, references, J and Jdot (``dim`` rows in all) at the state
        of the last ``model.update`` and time t to ``out``."""

    def compiled_rows(self) -> RowProgram | None:
        """The compiled form of :meth:`write_rows` (module docstring), or None: the compiled
        backend calls ``write_rows`` too (every task kind outside the built-ins)."""
        return None

    def reference_pieces(self, t: float) -> Sequence[np.ndarray]:
        """The references of :meth:`compiled_rows` at time t, in its order (flat arrays)."""
        raise NotImplementedError(f"{type(self).__name__} has no compiled rows")

    def evaluate(self, model: RobotModel, t: float) -> TaskEval:
        """:meth:`write_rows` with xd_err = xdot_ref - J v (eq. 7), for this task alone."""
        out = RowBuffers()
        self.write_rows(model, t, out)
        x, xd_ref, xdd_ref, J, Jdot = out.concatenated()
        return TaskEval(x, xd_ref - J.dot(model.v), xd_ref, xdd_ref, J, Jdot)

    def set_reference(self, reference: object) -> None:  # pragma: no cover - overridden
        raise NotImplementedError(f"{type(self).__name__} has no settable reference")

    def set_target(self, x: object, xd: object = None, xdd: object = None) -> None:
        """Track the target x (xdot xd, xddot xdd; default 0) from now on, set from the user's
        own loop between ticks (a :class:`~mptc.references.LiveTarget`; later calls update
        it in place). Units of the task's coordinates (joint tasks: joint angles [rad] or
        positions [m])."""
        ref = getattr(self, "reference", None)
        if isinstance(ref, LiveTarget):
            ref.set(x, xd, xdd)
            return
        if ref is None:
            raise TaskReferenceError(f"task {self.name!r} ({type(self).__name__}) takes no target")
        live = LiveTarget(x, xd, xdd)
        self.set_reference(live)

    def row_labels(self) -> list[str]:
        """Names of the task coordinates, for logs and plots."""
        return [f"{self.name}[{i}]" for i in range(self.dim)]

    def row_units(self) -> list[str]:
        """Unit of each task coordinate (of x_err; xd_err is in it per second), for logs and
        plots; "1" when a task does not say."""
        return ["1"] * self.dim
