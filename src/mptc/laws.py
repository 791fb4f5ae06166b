"""Task laws: each law computes the desired task forces f_k,des of the rows of its tasks.

* :class:`MPTCLaw` -- the Modular Passive Tracking Controller, eq. (17) (equivalently (55)):
  f_des = T_k tau_g + M_k Q_k v + M_k xddot_ref + (C_k + D_k) xdot_err + K_k x_err
* :class:`IDLaw` -- Inverse Dynamics with constant acceleration gains, eq. (52):
  J_k M^-1 tau = J_k M^-1 tau_g + Q_k v + xddot_ref + D_ID xdot_err + P_ID x_err,
  written as the force f_des = M_k (right-hand side) so that both laws share one stack.

Every law carries the task impedance (K_k, D_k): MPTC uses it as its gains; for ID it is the
reference impedance against which the Lyapunov monitor measures passivity (eq. 13).
PD+ control is the fully coupled MPTC (FC-PTC, :func:`mptc.granularity.fully_coupled`).

**Adding a law** is one subclass of :class:`Law` with a :meth:`Law.desired_forces`
classmethod: it gets a :class:`LawRows` with the task-space terms of the rows of *all* tasks
that use the law (vectorised) and returns their forces. Nothing else changes. A law may also
state the affine form the compiled kernel evaluates (:attr:`Law.compiled_form`); without one
its rows are computed by :meth:`Law.desired_forces` on either code path.

**ID gain matching** (:meth:`IDLaw.match_gains`) is an explicit step: an :class:`IDLaw`
given no acceleration gains has them set to kp = M_k0^-1 K, kd = M_k0^-1 D at the first
state the stack is evaluated at (:meth:`mptc.stack.TaskStack.prepare_laws`), so ID and MPTC
start with the same closed-loop behaviour; ``IDLaw.kp``, ``kd`` and ``matched`` show the
result.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np

from mptc.errors import GainError
from mptc.linalg import block_diag, real_array
from mptc.reals import DAMPING, ID_GAIN, STIFFNESS, GainRange, gain_entries_problem


def _numeric(value: object, task: str, param: str) -> np.ndarray:
    """``value`` as a float array; GainError naming task and parameter for strings, None,
    complex numbers and anything else that is not numbers."""
    try:
        return real_array(value)
    except (TypeError, ValueError):
        raise GainError(
            f"task {task!r}: {param} must be a number, a vector or a matrix of numbers "
            f"(not strings or None), got {value!r}"
        ) from None


def gain_matrix(
    value: object, dim: int, task: str, param: str, *, definite: bool = True
) -> np.ndarray:
    """A symmetric gain matrix from a scalar, a diagonal vector or a full (dim x dim) matrix.

    Raises GainError naming task and parameter when the shape is wrong, an entry is not finite,
    the matrix is not symmetric, or it is not positive definite (semi-definite if not ``definite``).
    """
    arr = _numeric(value, task, param)
    entries = arr
    if arr.ndim == 0:
        arr = float(arr) * np.eye(dim)
    elif arr.ndim == 1 and arr.shape[0] == dim:
        arr = np.diag(arr)
    elif arr.shape != (dim, dim):
        raise GainError(
            f"task {task!r}: {param} must be a scalar, a vector of {dim} or a {dim}x{dim} matrix, "
            f"got shape {arr.shape}: {np.asarray(value).tolist()}"
        )
    if not np.isfinite(arr).all():
        raise GainError(f"task {task!r}: {param} has non-finite entries: {arr.tolist()}")
    if not np.allclose(arr, arr.T, rtol=1e-9, atol=1e-12):
        raise GainError(f"task {task!r}: {param} must be symmetric, got {arr.tolist()}")
    _check_entries(entries, task, param, STIFFNESS if definite else DAMPING)
    eig = np.linalg.eigvalsh(arr)
    if (definite and eig[0] <= 0) or eig[0] < 0:
        kind = (STIFFNESS if definite else DAMPING).kind
        raise GainError(
            f"task {task!r}: {param} must be {kind}; smallest eigenvalue is {eig[0]:.6g} "
            f"(value {np.asarray(value).tolist()})"
        )
    return arr


def _frozen(arr: np.ndarray) -> np.ndarray:
    out = np.array(arr, dtype=float)  # a copy: never freeze the caller's array
    out.setflags(write=False)
    return out


@dataclass
class LawRows:
    """The rows of all tasks of one law class at one tick (what :meth:`Law.desired_forces`
    reads), in stack order. n_g rows; per task block ``bounds[i]`` of law ``laws[i]``.

    ``x_err, xd_err, xdd_ref`` (eq. 7); ``T_tau_g`` = T_k tau_g (eq. 12); ``Qv`` = Q_k v
    (eq. 6); ``coriolis_accel`` = M_k^-1 C_k xdot_err (eq. 11: C_k xd_err = M_k times it,
    computed without forming C_k); ``Mk`` and ``Li`` the block-diagonal M_k
    (eq. 9) and J_k M^-1 J_k^T of these rows (n_g x n_g). :meth:`gain` gives the block
    diagonal of one gain over the blocks (cached while the laws' gain arrays stay the same).
    """

    laws: list[Law]
    bounds: list[tuple[int, int]]
    x_err: np.ndarray
    xd_err: np.ndarray
    xdd_ref: np.ndarray
    T_tau_g: np.ndarray
    Qv: np.ndarray
    coriolis_accel: np.ndarray
    Mk: np.ndarray
    Li: np.ndarray
    gain: Callable[[str], np.ndarray]


class Law(ABC):
    """A task law with its impedance K [N/m | Nm/rad], D [Ns/m | Nms/rad] (eq. 13).

    K and D become read-only copies when the stack binds the law: assign a new matrix
    (``law.K = ...``) to change a gain, the stack notices (``gain_version`` counts the
    assignments to the attributes named in ``gains``); in-place edits raise instead.
    """

    kind: ClassVar[str]
    #: names of the law's gain attributes (a subclass with gains of its own adds them)
    gains: ClassVar[tuple[str, ...]] = ("K", "D")
    #: how often a gain was assigned (the stack rebuilds its constants when it changes)
    gain_version: int = 0
    #: which of the two affine forms of :func:`affine_force` the law is, with the gains
    #: (A, B) of :meth:`compiled_gains`: both backends evaluate that one form (numpy:
    #: :func:`affine_force`, compiled: ``_kernel.cpp: stacked_terms``); None: the law's own
    #: :meth:`desired_forces` computes its rows on both.
    compiled_form: ClassVar[Literal["force", "acceleration"] | None] = None
    #: True when :meth:`desired_forces` is eq. (17) with the law's impedance (K, D)
    passive: ClassVar[bool] = False

    def __init__(self, K: object, D: object) -> None:
        self._K, self._D = K, D
        self.K = self.D = np.zeros((0, 0))

    def bind(self, dim: int, task: str) -> None:
        """Validate the gains against the task dimension (called by the stack)."""
        self.K = _frozen(gain_matrix(self._K, dim, task, "K (stiffness)"))
        self.D = _frozen(gain_matrix(self._D, dim, task, "D (damping)", definite=False))

    def __setattr__(self, name: str, value: object) -> None:
        object.__setattr__(self, name, value)
        if name in self.gains:
            object.__setattr__(self, "gain_version", self.gain_version + 1)

    @property
    def needs_state(self) -> bool:
        """True while the law must see the first state before it can act (:meth:`prepare`)."""
        return False

    def prepare(self, Li: np.ndarray) -> None:
        """Complete the law at the first evaluated state, from its task's J M^-1 J^T (a law
        that needs no state has nothing to do)."""
        return None

    def compiled_gains(self) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) of :attr:`compiled_form`."""
        raise NotImplementedError(f"{type(self).__name__} has no compiled form")

    @classmethod
    @abstractmethod
    def desired_forces(cls, rows: LawRows) -> np.ndarray:
        """f_des of every row of ``rows`` (all tasks of this law class)."""


def affine_force(
    rows: LawRows, form: Literal["force", "acceleration"], A: np.ndarray, B: np.ndarray
) -> np.ndarray:
    """The two affine laws, per block with the block-diagonal gains A, B of the rows' laws:

    * ``"force"``, eq. (17): f = A x_err + B xd_err + T tau_g + M_k (Q_k v + xddot_ref) +
      C_k xd_err (MPTC: A = K_k, B = D_k; C_k xd = M_k (M_k^-1 C_k xd), the coriolis_accel);
    * ``"acceleration"``, eq. (52) as a force: f = T tau_g + M_k (A x_err + B xd_err + Q_k v +
      xddot_ref) (ID: A = P_ID, B = D_ID).

    The compiled backend evaluates the same two forms (``_kernel.cpp: stacked_terms``)."""
    if form == "force":
        f = A.dot(rows.x_err)
        f += B.dot(rows.xd_err)
        f += rows.T_tau_g
        f += rows.Mk.dot(rows.Qv + rows.xdd_ref + rows.coriolis_accel)
        return f
    a = A.dot(rows.x_err)
    a += B.dot(rows.xd_err)
    a += rows.Qv
    a += rows.xdd_ref
    return rows.T_tau_g + rows.Mk.dot(a)


def passive_force(rows: LawRows) -> np.ndarray:
    """Eq. (17) with the impedance (K_k, D_k) of each row's law (the Lyapunov monitor's
    reference force, and the MPTC law)."""
    return affine_force(rows, "force", rows.gain("K"), rows.gain("D"))


class MPTCLaw(Law):
    """MPTC task law, eq. (17). K: stiffness [N/m] or [Nm/rad]; D: damping [Ns/m] or [Nms/rad]."""

    kind = "mptc"
    compiled_form = "force"
    passive = True

    def compiled_gains(self) -> tuple[np.ndarray, np.ndarray]:
        return self.K, self.D

    @classmethod
    def desired_forces(cls, rows: LawRows) -> np.ndarray:
        return passive_force(rows)


class IDLaw(Law):
    """Inverse Dynamics task law, eq. (52), with constant acceleration gains.

    K, D: the reference impedance (Lyapunov monitor). kp [1/s^2], kd [1/s]: scalars, diagonal
    vectors or matrices; when omitted they are matched at the first state (module docstring).
    """

    kind = "id"
    compiled_form = "acceleration"
    gains = ("K", "D", "kp", "kd")

    def __init__(
        self, K: object, D: object, kp: object | None = None, kd: object | None = None
    ) -> None:
        super().__init__(K, D)
        self._kp, self._kd = kp, kd
        self.kp: np.ndarray | None = None
        self.kd: np.ndarray | None = None
        #: True when kp, kd were matched to the task inertia (not given)
        self.matched = False

    def bind(self, dim: int, task: str) -> None:
        super().bind(dim, task)
        if (self._kp is None) != (self._kd is None):
            raise GainError(f"task {task!r}: give both kp and kd of the ID law, or neither")
        if self._kp is not None:
            self.kp = _accel_gain(self._kp, dim, task, "kp")
            self.kd = _accel_gain(self._kd, dim, task, "kd")

    @property
    def needs_state(self) -> bool:
        return self.kp is None or self.kd is None

    def prepare(self, Li: np.ndarray) -> None:
        if self.needs_state:
            self.match_gains(Li)

    def match_gains(self, Li: np.ndarray) -> None:
        """Set kp = M_k^-1 K, kd = M_k^-1 D with M_k^-1 = Li = J M^-1 J^T (the undamped
        inverse task inertia, finite also at a singular first state): the ID law then starts
        with the same closed loop as the MPTC one."""
        self.kp, self.kd = _frozen(Li @ self.K), _frozen(Li @ self.D)
        self.matched = True

    def compiled_gains(self) -> tuple[np.ndarray, np.ndarray]:
        assert self.kp is not None and self.kd is not None  # prepared before any tick
        return self.kp, self.kd

    @classmethod
    def desired_forces(cls, rows: LawRows) -> np.ndarray:
        """Eq. (52) as a force (:func:`affine_force`, "acceleration", A = P_ID, B = D_ID)."""
        return affine_force(rows, "acceleration", rows.gain("kp"), rows.gain("kd"))


def _check_entries(arr: np.ndarray, task: str, param: str, gain: GainRange) -> None:
    """A scalar or diagonal gain's entries within the range the schema also checks
    (:func:`mptc.reals.gain_entries_problem`); GainError naming task and parameter."""
    problem = gain_entries_problem(arr, gain)
    if problem is not None:
        raise GainError(f"task {task!r}: {param} {problem}")


def _accel_gain(value: object, dim: int, task: str, param: str) -> np.ndarray:
    arr = _numeric(value, task, param)
    entries = arr
    if arr.ndim == 0:
        arr = float(arr) * np.eye(dim)
    elif arr.ndim == 1 and arr.shape[0] == dim:
        arr = np.diag(arr)
    if arr.shape != (dim, dim) or not np.isfinite(arr).all():
        raise GainError(
            f"task {task!r}: {param} must be a finite scalar, vector of {dim} or "
            f"{dim}x{dim} matrix, got {np.asarray(value).tolist()}"
        )
    _check_entries(entries, task, param, ID_GAIN)
    if np.linalg.eigvals(arr).real.min() <= 0:
        raise GainError(f"task {task!r}: {param} must have eigenvalues with positive real part")
    return _frozen(arr)


def block_gain(laws: list[Law], name: str) -> np.ndarray:
    """The block diagonal of attribute ``name`` (e.g. "K") of ``laws``, in order."""
    return block_diag([np.asarray(getattr(law, name)) for law in laws])
