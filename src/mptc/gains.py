"""Gains that fit the robot: damping from a damping ratio, and the sampled loop's stability.

Under eq. (17) the error of task k obeys, near a state where the task inertia
Lambda_k = (J_k M^-1 J_k^T)^-1 (eq. 9) is about constant,

    Lambda_k xdd_err + D_k xd_err + K_k x_err = 0                                (E)

(C_k xd_err is power-neutral and vanishes at rest). The functions here design D_k for (E)
from K_k and a damping ratio (:func:`damping_from_ratio`), K_k from a natural frequency
(:func:`stiffness_from_frequency`), and tell whether the closed loop sampled at ``dt`` by a
given integrator is stable (:func:`sampled_stability`): the continuous loop (E) is stable
for any K > 0, D >= 0, but a light joint with a large damping has |lambda| dt beyond the
integrator's limit and the simulation (or the real robot's loop) diverges.

Everything works on the inverse task inertia Li = J M^-1 J^T, which stays finite at a
singular state (where it is singular, damping from a ratio is refused).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from mptc.errors import ConfigurationError, GainError
from mptc.reals import DAMPING_RATIO, Real

#: [rad/s] a natural frequency of the task error dynamics
FREQUENCY = Real(gt=0.0, unit="rad/s")

if TYPE_CHECKING:
    from mptc.laws import Law
    from mptc.model import RobotModel
    from mptc.scenarios.spec import RunSpec
    from mptc.stack import TaskStack
    from mptc.tasks import Task

#: the step may be at most this fraction of the integrator's stability limit before
#: :func:`sampled_stability` warns: beyond it the loop is unstable (>= 1) or rings near its
#: limit, where the per-task estimate, which ignores the coupling between tasks, is too
#: close to call (the built-in fixed-base scenarios' stiff foot tasks sit at 57%)
WARN_STEP_FRACTION = 0.8

#: Li eigenvalues below this fraction of the largest make a task singular for
#: :func:`damping_from_ratio` (as the controller's damped task inertia, mptc.linalg)
SINGULAR_REL = 1e-8


def _sym_sqrt(A: np.ndarray) -> np.ndarray:
    """The symmetric square root of a symmetric positive semi-definite matrix."""
    w, V = np.linalg.eigh(0.5 * (A + A.T))
    return (V * np.sqrt(np.clip(w, 0.0, None))) @ V.T


def _task_sqrt_inertia(Li: np.ndarray, task: str) -> tuple[np.ndarray, np.ndarray]:
    """(Lambda^1/2, Lambda^-1/2) from Li = Lambda^-1; GainError when Li is singular."""
    w, V = np.linalg.eigh(0.5 * (Li + Li.T))
    if w.size == 0 or w[0] <= SINGULAR_REL * max(w[-1], 0.0):
        raise GainError(
            f"task {task!r}: the task is singular at this state (smallest eigenvalue of "
            f"J M^-1 J^T is {w[0] if w.size else 0:.3g}), so a damping ratio has no meaning "
            "there: move the initial posture away from the singularity or give D explicitly"
        )
    return (V / np.sqrt(w)) @ V.T, (V * np.sqrt(w)) @ V.T


def damping_from_ratio(
    K: np.ndarray, Li: np.ndarray, zeta: float = 1.0, task: str = "task"
) -> np.ndarray:
    """D = 2 zeta Lambda^1/2 (Lambda^-1/2 K Lambda^-1/2)^1/2 Lambda^1/2, Lambda = Li^-1.

    The damping of the task error dynamics (E) of eq. (17), Lambda xdd + D xd + K x = 0, with
    the same ratio ``zeta`` in every mode: with y = Lambda^1/2 x it reads
    ydd + 2 zeta Omega yd + Omega^2 y = 0, Omega = (Lambda^-1/2 K Lambda^-1/2)^1/2, so each
    eigen-direction of Omega is a mass-spring-damper of natural frequency omega_i and ratio
    zeta (zeta = 1: critically damped, eigenvalues -omega_i twice). For a 1-D task (or K
    and Lambda diagonal in the same axes) this is D = 2 zeta sqrt(K Lambda). ``K`` is the
    (dim x dim) SPD stiffness, ``Li`` = J M^-1 J^T at the state the design is for; D is
    symmetric positive definite. GainError when zeta <= 0 or Li is singular.
    """
    DAMPING_RATIO.check(zeta, f"task {task!r}: damping_ratio", GainError)
    L_half, L_mhalf = _task_sqrt_inertia(Li, task)
    omega = _sym_sqrt(L_mhalf @ K @ L_mhalf)
    D = 2.0 * zeta * (L_half @ omega @ L_half)
    return 0.5 * (D + D.T)


def stiffness_from_frequency(omega: float, Li: np.ndarray, task: str = "task") -> np.ndarray:
    """K = omega^2 Lambda (Lambda = Li^-1): every mode of (E) has natural frequency
    ``omega`` [rad/s] (then D = 2 zeta omega Lambda from :func:`damping_from_ratio`)."""
    FREQUENCY.check(omega, f"task {task!r}: natural frequency", GainError)
    L_half, _ = _task_sqrt_inertia(Li, task)
    K = omega**2 * (L_half @ L_half)
    return 0.5 * (K + K.T)


def error_dynamics(Kacc: np.ndarray, Dacc: np.ndarray) -> np.ndarray:
    """A of the first-order form of (E), d/dt [x; xd] = A [x; xd], from the acceleration
    gains Kacc = Li K, Dacc = Li D (an ID law's kp, kd, eq. 52): A = [[0, I], [-Kacc, -Dacc]]."""
    n = Kacc.shape[0]
    return np.block([[np.zeros((n, n)), np.eye(n)], [-Kacc, -Dacc]])


# -- one step of each integrator on the linear error dynamics y' = A y --------------------
def _rk4(A: np.ndarray, h: float) -> np.ndarray:
    """Classic RK4 with the controller evaluated at every stage (mptc.sim.pinocchio_sim)."""
    n = A.shape[0]
    hA = h * A
    P, out = np.eye(n), np.eye(n)
    for k in range(1, 5):
        P = P @ hA / k
        out = out + P
    return out


def _semi_implicit_euler(A: np.ndarray, h: float) -> np.ndarray:
    """v1 = v + h a(x, v), x1 = x + h v1 (the Pinocchio simulator's sampled loop)."""
    n = A.shape[0] // 2
    Ax, Av = A[n:, :n], A[n:, n:]
    eye = np.eye(n)
    return np.block([[eye + h * h * Ax, h * (eye + h * Av)], [h * Ax, eye + h * Av]])


def _zero_order_hold(A: np.ndarray, h: float) -> np.ndarray:
    """The control a = Ax x + Av v held over the step, the plant integrated exactly
    (x1 = x + h v + h^2/2 a, v1 = v + h a): MuJoCo with its control period ``dt``."""
    n = A.shape[0] // 2
    Ax, Av = A[n:, :n], A[n:, n:]
    eye = np.eye(n)
    return np.block([[eye + 0.5 * h * h * Ax, h * eye + 0.5 * h * h * Av], [h * Ax, eye + h * Av]])


#: integrator name -> its one-step map of y' = A y over a step h (a new integrator adds one)
STEP_MAPS: dict[str, Callable[[np.ndarray, float], np.ndarray]] = {
    "rk4": _rk4,
    "semi_implicit_euler": _semi_implicit_euler,
    "zero_order_hold": _zero_order_hold,
}


def _rk4_polynomial(z: np.ndarray) -> np.ndarray:
    """RK4's stability function R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24 (its map is R(hA))."""
    return 1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)))


#: integrators whose one-step map is a function R(hA) of hA: its eigenvalues are R(h lambda)
#: for the eigenvalues lambda of A, so A is decomposed once instead of once per step tried
STABILITY_FUNCTIONS: dict[str, Callable[[np.ndarray], np.ndarray]] = {"rk4": _rk4_polynomial}


def _step_map(integrator: str) -> Callable[[np.ndarray, float], np.ndarray]:
    try:
        return STEP_MAPS[integrator]
    except KeyError:
        raise ConfigurationError(
            f"unknown integrator {integrator!r}; use one of {', '.join(STEP_MAPS)}"
        ) from None


def spectral_radius(A: np.ndarray, h: float, integrator: str) -> float:
    """rho of the integrator's one-step map of y' = A y over a step h: the sampled loop
    is stable when rho <= 1 (bounded), asymptotically so when rho < 1."""
    return float(np.abs(np.linalg.eigvals(_step_map(integrator)(A, h))).max())


def stability_limit(A: np.ndarray, integrator: str, h0: float) -> float:
    """The largest step h [s] with a stable one-step map (rho <= 1 + 1e-9) for y' = A y,
    found by doubling from ``h0`` (or halving) and bisection; inf when every step is stable
    (A = 0). Exact for the linear dynamics and any integrator of :data:`STEP_MAPS`."""
    step = _step_map(integrator)
    if not np.any(A):
        return float("inf")
    R = STABILITY_FUNCTIONS.get(integrator)
    lam = np.linalg.eigvals(A) if R is not None else np.zeros(0)

    def stable(h: float) -> bool:
        if R is not None:
            return float(np.abs(R(h * lam)).max()) <= 1.0 + 1e-9
        return float(np.abs(np.linalg.eigvals(step(A, h))).max()) <= 1.0 + 1e-9

    lo, hi = 0.0, h0
    while stable(hi):
        lo, hi = hi, 2.0 * hi
        if hi > 1e6:
            return float("inf")
    while lo == 0.0 and hi > 1e-12:  # unstable at h0: find a stable step below
        if stable(0.5 * hi):
            lo = 0.5 * hi
        else:
            hi = 0.5 * hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if stable(mid):
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-5 * hi:
            break
    return lo


@dataclass
class TaskStability:
    """The sampled-loop stability of one task's error dynamics (E) at one state.

    ``eigenvalues`` of A (:func:`error_dynamics`) [1/s]; ``fastest`` the largest |lambda|;
    ``dt`` the step, ``limit_s`` the integrator's stability limit for this task,
    ``step_fraction = dt / limit_s`` (>= 1: unstable; > :data:`WARN_STEP_FRACTION`: near
    the limit) and ``warning`` the text to print (None when fine).
    """

    task: str
    eigenvalues: np.ndarray
    fastest: float
    dt: float
    integrator: str
    limit_s: float
    step_fraction: float
    warning: str | None
    #: why the task was not estimated (e.g. its frame is held by a contact), else None
    skipped: str | None = None


def sampled_stability(
    task: str, Kacc: np.ndarray, Dacc: np.ndarray, dt: float, integrator: str
) -> TaskStability:
    """Whether task ``task`` with acceleration gains Kacc = Li K, Dacc = Li D (eq. 17 in
    the form (E), or an ID law's kp, kd) is stable sampled at ``dt`` [s] by ``integrator``
    (one of :data:`STEP_MAPS`), with the warning to print when ``dt`` is beyond
    :data:`WARN_STEP_FRACTION` of the stability limit."""
    A = error_dynamics(np.asarray(Kacc, float), np.asarray(Dacc, float))
    lam = np.linalg.eigvals(A)
    fastest = float(np.abs(lam).max()) if lam.size else 0.0
    limit = stability_limit(A, integrator, dt)
    frac = dt / limit if np.isfinite(limit) and limit > 0 else (0.0 if limit > 0 else np.inf)
    warning = None
    if frac > WARN_STEP_FRACTION:
        kind = "unstable" if frac >= 1.0 else "near the stability limit"
        warning = (
            f"task {task!r}: the sampled loop is {kind}: fastest mode |lambda| = "
            f"{fastest:.4g} 1/s, |lambda| dt = {fastest * dt:.3g}; {integrator} at dt = "
            f"{dt:g} s is stable up to dt = {limit:.3g} s for this task (dt is "
            f"{100 * frac:.0f}% of it, warning above {100 * WARN_STEP_FRACTION:.0f}%): lower "
            "the task's D (or K), use damping_ratio, or a smaller simulator.dt"
        )
    return TaskStability(task, lam, fastest, dt, integrator, limit, frac, warning)


def task_inverse_inertia(task: Task, model: RobotModel, t: float = 0.0) -> np.ndarray:
    """Li = J M^-1 J^T of ``task`` (the inverse of eq. 9) at the state of the model's last
    ``update``."""
    terms = model.terms
    if terms is None:
        raise ConfigurationError("call model.update(q, v) before task_inverse_inertia")
    J = task.evaluate(model, t).J
    return J @ terms.Minv @ J.T


def acceleration_gains(law: Law, Li: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(Kacc, Dacc) of the task error dynamics (E) under ``law``: an ID law's kp, kd when it
    has them (eq. 52), else Li K, Li D (eq. 17; what ID gain matching gives too)."""
    kp, kd = getattr(law, "kp", None), getattr(law, "kd", None)
    if kp is not None and kd is not None:
        return np.asarray(kp, float), np.asarray(kd, float)
    return Li @ law.K, Li @ law.D


def stack_stability(
    stack: TaskStack,
    q: np.ndarray,
    v: np.ndarray,
    dt: float,
    integrator: str,
    t: float = 0.0,
    skip: dict[str, str] | None = None,
) -> list[TaskStability]:
    """:func:`sampled_stability` of every task of ``stack`` at the state (q, v), time t;
    the tasks named in ``skip`` are reported with its reason instead (``skipped``)."""
    model = stack.model
    model.update(q, v)
    skip = skip or {}
    out = []
    for e in stack.entries:
        if e.task.name in skip:
            nan = float("nan")
            out.append(
                TaskStability(
                    e.task.name, np.zeros(0), nan, dt, integrator, nan, 0.0, None, skip[e.task.name]
                )
            )
            continue
        Kacc, Dacc = acceleration_gains(e.law, task_inverse_inertia(e.task, model, t))
        out.append(sampled_stability(e.task.name, Kacc, Dacc, dt, integrator))
    return out


class StabilityWarning(UserWarning):
    """A task whose sampled loop is unstable or near its limit at the initial state
    (:func:`sampled_stability`); issued at the start of a run and printed by ``mptc check``."""


def loop_integrator(simulator_type: str, integrator: str) -> str:
    """The :data:`STEP_MAPS` entry of a scenario's simulator: the Pinocchio simulator's
    integrator, or a zero-order hold at the control period for MuJoCo."""
    return integrator if simulator_type == "pinocchio" else "zero_order_hold"


#: why a task held by a contact has no per-task estimate (:func:`scenario_stability`)
CONTACT_HELD = "its frame is a contact: the contact holds it, not estimated"


def scenario_stability(built: RunSpec, free: tuple[str, ...] = ()) -> list[TaskStability]:
    """:func:`stack_stability` of a built scenario (:func:`mptc.scenarios.loader.build`) at
    its initial state, step and loop integrator; the tasks a contact holds
    (``built.contact_held_tasks``) are reported skipped, but those named in ``free`` (a
    walk's swing foot, which no contact holds in single support)."""
    held = [name for name in built.contact_held_tasks if name not in free]
    return stack_stability(
        built.stack,
        built.q0,
        built.v0,
        built.settings.dt,
        built.settings.loop_integrator,
        skip=dict.fromkeys(held, CONTACT_HELD),
    )
