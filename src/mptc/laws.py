"""Per-task control laws, each giving the desired task force f_k,des of its task.

* :class:`MPTCLaw` -- the Modular Passive Tracking Controller, eq. (17) (equivalently (55)):
  f_des = T_k tau_g + M_k Q_k v + M_k xddot_ref + (C_k + D_k) xdot_err + K_k x_err
* :class:`IDLaw` -- Inverse Dynamics with constant acceleration gains, eq. (52):
  J_k M^-1 tau = J_k M^-1 tau_g + Q_k v + xddot_ref + D_ID xdot_err + P_ID x_err,
  written as the force f_des = M_k (right-hand side) so that both laws share one stack.

Both laws carry the task impedance (K_k, D_k): MPTC uses it as its gains; for ID it is the
reference impedance against which the Lyapunov monitor measures passivity, and the default
ID gains are matched to it at the first state (P_ID = M_k0^-1 K, D_ID = M_k0^-1 D), so ID
and MPTC start with the same closed-loop behaviour.
PD+ control is the fully coupled MPTC (FC-PTC, :func:`mptc.stack.fully_coupled`), Sec. IV-B.
"""

from __future__ import annotations

import numpy as np

from mptc.errors import GainError
from mptc.model import DynamicsTerms
from mptc.tasks.base import TaskEval
from mptc.taskspace import TaskSpace


def gain_matrix(
    value: object, dim: int, task: str, param: str, *, definite: bool = True
) -> np.ndarray:
    """A symmetric gain matrix from a scalar, a diagonal vector or a full (dim x dim) matrix.

    Raises GainError naming task and parameter when the shape is wrong, an entry is not finite,
    the matrix is not symmetric, or it is not positive definite (semi-definite if not ``definite``).
    """
    arr = np.asarray(value, dtype=float)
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
    eig = np.linalg.eigvalsh(arr)
    if (definite and eig[0] <= 0) or eig[0] < 0:
        kind = "positive definite" if definite else "positive semi-definite"
        raise GainError(
            f"task {task!r}: {param} must be {kind}; smallest eigenvalue is {eig[0]:.6g} "
            f"(value {np.asarray(value).tolist()})"
        )
    return arr


def _frozen(arr: np.ndarray) -> np.ndarray:
    out = np.array(arr, dtype=float)  # a copy: never freeze the caller's array
    out.setflags(write=False)
    return out


class MPTCLaw:
    """MPTC task law, eq. (17). K: stiffness [N/m] or [Nm/rad]; D: damping [Ns/m] or [Nms/rad]."""

    kind = "mptc"

    def __init__(self, K: object, D: object) -> None:
        self._K, self._D = K, D
        self.K = self.D = np.zeros((0, 0))

    def bind(self, dim: int, task: str) -> None:
        """Validate the gains against the task dimension (called by the stack).

        K and D become read-only copies: assign a new matrix (``law.K = ...``) to change a
        gain, the stack notices; in-place edits would go unnoticed, so they raise instead.
        """
        self.K = _frozen(gain_matrix(self._K, dim, task, "K (stiffness)"))
        self.D = _frozen(gain_matrix(self._D, dim, task, "D (damping)", definite=False))

    def desired_force(self, ts: TaskSpace, ev: TaskEval, terms: DynamicsTerms) -> np.ndarray:
        return passive_force(self.K, self.D, ts, ev, terms)


def passive_force(
    K: np.ndarray, D: np.ndarray, ts: TaskSpace, ev: TaskEval, terms: DynamicsTerms
) -> np.ndarray:
    """The MPTC desired task force of eq. (17)."""
    return (
        ts.T @ terms.tau_g + ts.Mk @ (ts.Qv + ev.xdd_ref) + (ts.Ck + D) @ ev.xd_err + K @ ev.x_err
    )


class IDLaw:
    """Inverse Dynamics task law, eq. (52), with constant acceleration gains.

    kp [1/s^2], kd [1/s]: scalars, diagonal vectors or matrices. When omitted they are matched
    to the impedance (K, D) with the task inertia at the first evaluated state.
    """

    kind = "id"

    def __init__(
        self, K: object, D: object, kp: object | None = None, kd: object | None = None
    ) -> None:
        self._K, self._D, self._kp, self._kd = K, D, kp, kd
        self.K = self.D = np.zeros((0, 0))
        self.kp: np.ndarray | None = None
        self.kd: np.ndarray | None = None
        self._task = ""

    def bind(self, dim: int, task: str) -> None:
        self._task = task
        self.K = _frozen(gain_matrix(self._K, dim, task, "K (stiffness)"))
        self.D = _frozen(gain_matrix(self._D, dim, task, "D (damping)", definite=False))
        if (self._kp is None) != (self._kd is None):
            raise GainError(f"task {task!r}: give both kp and kd of the ID law, or neither")
        if self._kp is not None:
            self.kp = _accel_gain(self._kp, dim, task, "kp")
            self.kd = _accel_gain(self._kd, dim, task, "kd")

    def match_gains(self, Li: np.ndarray) -> None:
        """Set kp = M_k^-1 K, kd = M_k^-1 D with M_k^-1 = Li = J M^-1 J^T (the undamped
        inverse task inertia, finite also at a singular first state): the ID law then starts
        with the same closed loop as the MPTC one."""
        self.kp, self.kd = Li @ self.K, Li @ self.D

    def desired_force(self, ts: TaskSpace, ev: TaskEval, terms: DynamicsTerms) -> np.ndarray:
        if self.kp is None or self.kd is None:
            self.match_gains(ts.Li)
        assert self.kp is not None and self.kd is not None
        return ts.T @ terms.tau_g + ts.Mk @ (
            ts.Qv + ev.xdd_ref + self.kd @ ev.xd_err + self.kp @ ev.x_err
        )


def _accel_gain(value: object, dim: int, task: str, param: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = float(arr) * np.eye(dim)
    elif arr.ndim == 1 and arr.shape[0] == dim:
        arr = np.diag(arr)
    if arr.shape != (dim, dim) or not np.isfinite(arr).all():
        raise GainError(
            f"task {task!r}: {param} must be a finite scalar, vector of {dim} or "
            f"{dim}x{dim} matrix, got {np.asarray(value).tolist()}"
        )
    if np.linalg.eigvals(arr).real.min() <= 0:
        raise GainError(f"task {task!r}: {param} must have eigenvalues with positive real part")
    return arr


Law = MPTCLaw | IDLaw
