"""The whole sampled closed loop, linearised at a state: does a small error grow?

:mod:`mptc.gains` estimates each task's loop on its own (eq. 17's error dynamics (E) with a
constant task inertia): a design aid that ignores the coupling between tasks, the contacts,
the plant's own joint terms (armature, damping) and any difference between the controller's
model and the plant. This module asks the loop itself. One control period of a built
scenario is the map

    F: (q, v) -> (q+, v+)    sim.reset(q, v, t); tau = controller(q, v, t); sim.step(tau)

(the controller and the simulator exactly as :func:`mptc.run.simulate` runs them). Its
Jacobian A = dF/d(q, v) at the state the nominal loop reaches after :data:`SETTLE_S` s
from the initial state (a robot set on the floor first settles into its contacts: at the
initial state itself a contact about to close makes the differences meaningless), by
central finite differences over the
2 nv tangent directions (q perturbed with ``pin.integrate``, the result compared with
``pin.difference``), has eigenvalues z_i; the loop is locally unstable when the spectral
radius rho = max |z_i| exceeds 1. The growth rate sigma = ln(rho) / dt [1/s] says how fast:
a small error grows by e^(sigma t). The loop is *unstable* when sigma > :data:`UNSTABLE_RATE`
(an error that at least doubles within ln 2 / UNSTABLE_RATE s), which leaves room for the
finite differences' round-off and for the neutral modes (eigenvalue 1) of a free base, AND
the nonlinear loop confirms it: started :data:`CONFIRM_SIZE` along the fastest mode, its
distance from the nominal loop grows over T = min(CONFIRM_S, ln(CONFIRM_GROWTH) / sigma) (the
time the linearisation needs to grow the error CONFIRM_GROWTH-fold, still small) by at least
half the predicted logarithmic growth, ln g >= sigma T / 2. The confirmation is needed because the loop is only piecewise smooth: a
joint resting on its MuJoCo range limit (Talos' grippers) or a QP constraint switching gives
a finite-difference "mode" with |z| ~ 1.8 that the real loop never follows (the limit holds).

What it does not see (documented in docs/scenarios.md, ``mptc check``): the state of delayed
or lagging actuators and of sensor noise (F starts each period from empty actuator history),
events, and anything beyond the settling time (a fall after a push) but, for a walk, the
middle of its first single-support phase (:func:`single_support_stability`: the stance sole
the only contact, the swing foot under its task), where the loop is linearised a second time.
It predicts divergence of the nominal loop near where it starts, not survival of a run. A
loop that diverges while settling is unstable (said, with the time).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import partial
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from mptc.errors import SolverError, StateError
from mptc.run.recorders import joint_torques
from mptc.sim.base import StageController

if TYPE_CHECKING:
    from mptc.model import RobotModel
    from mptc.scenarios.spec import RunSpec

#: [1/s] growth rate beyond which the loop is called unstable (an error doubling in < 0.7 s)
UNSTABLE_RATE = 1.0
#: in a walk's single-support phase (of T s) the loop is unstable only when an error grows
#: more than this much within the phase, sigma > ln(SINGLE_SUPPORT_GROWTH) / T (if that is
#: above UNSTABLE_RATE): the phase ends, and a biped on one foot has a slow divergent mode
#: (its CoM over the stance sole) that the next double support recovers
SINGLE_SUPPORT_GROWTH = 10.0
#: finite-difference steps: [rad or m] on q (tangent space), [rad/s or m/s] on v
EPS_Q = 1e-6
EPS_V = 1e-6
#: size of the start error along the fastest mode (tangent-space norm) and horizon [s] of the
#: nonlinear confirmation of an unstable linearisation
CONFIRM_SIZE = 1e-5
CONFIRM_S = 0.3
#: the predicted growth the confirmation waits for (1e-5 -> 1e-3: still a small error)
CONFIRM_GROWTH = 100.0
#: [rad or m] a joint this close to a position limit rests on it (:func:`held_by_limits`)
LIMIT_HELD = 1e-3
#: [rad/s] velocity ringing (:func:`velocity_ringing`) beyond which a loop vibrates: smooth
#: motion at 1 kHz rings ~1e-8-1e-5 rad/s here, a mode bounded by the torque limits 1e-2-1
RINGING = 1e-3
#: [s] the ringing window of :func:`settle`, and the longest it settles a ringing loop
RING_WINDOW_S = 0.075
MAX_SETTLE_S = 1.0
#: [s] the nominal loop runs this long from the initial state before it is linearised
SETTLE_S = 0.3


@dataclass
class LoopStability:
    """The linearised one-period map of a closed loop at one state.

    ``rho`` the spectral radius of A; ``growth_rate`` sigma = ln(rho) / dt [1/s] (> 0: errors
    grow); ``dt`` the control period [s]; ``unstable_modes`` how many eigenvalues have
    |z| > exp(dt UNSTABLE_RATE); ``slowest_decay`` the largest |z| among the others, as a rate
    [1/s] (near 0: a mode that barely decays); ``eigenvalues`` all of them; ``unstable`` the
    verdict; ``t`` [s] the time of the state linearised at; ``note`` why it could not be
    computed or why it is unstable without a linearisation (diverged while settling)."""

    rho: float
    growth_rate: float
    dt: float
    unstable_modes: int
    eigenvalues: np.ndarray
    unstable: bool
    t: float = 0.0
    confirmed_growth: float | None = None
    confirm_s: float = CONFIRM_S
    #: joints left out of the linearisation: resting on a position limit (held_by_limits)
    held: list[str] = field(default_factory=list)
    note: str | None = None
    #: [1/s] the growth rate beyond which a mode counts as growing (:data:`UNSTABLE_RATE`)
    threshold: float = UNSTABLE_RATE

    def summary(self) -> str:
        """One line for ``mptc check``."""
        if self.note is not None:
            verdict = "UNSTABLE" if self.unstable else "not estimated"
            return f"closed loop: {verdict} ({self.note})"
        verdict = "UNSTABLE" if self.unstable else "stable"
        return (
            f"closed loop linearised at t = {self.t:g} s: spectral radius {self.rho:.6f} "
            f"over dt = {self.dt:g} s, growth rate {self.growth_rate:+.3g} 1/s "
            f"({self.unstable_modes} growing modes beyond {self.threshold:.3g} 1/s)"
            + (
                ""
                if self.confirmed_growth is None
                else f"; along its fastest mode the loop itself grew an error "
                f"{self.confirmed_growth:.3g}x in {self.confirm_s:.3g} s (predicted "
                f"{math.exp(self.growth_rate * self.confirm_s):.3g}x)"
            )
            + (
                ""
                if not self.held
                else f"; held by their range limits, not estimated: {', '.join(self.held)}"
            )
            + f": {verdict}"
        )


def _solver_state(controller: Any) -> list[tuple[Any, dict[str, Any]]]:
    """What the controller's ticks change in its solver (counters, warm start, the last
    solution): copied, so that linearising leaves a run's counters as they were."""
    out: list[tuple[Any, dict[str, Any]]] = []
    for obj in (getattr(controller, "solver", None), getattr(controller, "qp", None)):
        if obj is not None and all(obj is not o for o, _ in out):
            out.append(
                (
                    obj,
                    {
                        k: (v.copy() if isinstance(v, np.ndarray) else v)
                        for k, v in vars(obj).items()
                    },
                )
            )
    return out


@contextmanager
def _loop_kept(built: RunSpec, q: np.ndarray, v: np.ndarray, t: float) -> Iterator[None]:
    """The one place that snapshots the controller's solver state (:func:`_solver_state`):
    the public entry points tick the loop inside it, and leave the solver's counters as they
    were and the simulator reset at (q, v, t), whatever happens."""
    kept = _solver_state(built.controller)
    try:
        yield
    finally:
        for obj, state in kept:
            vars(obj).update(state)
        built.simulator.reset(q, v, t)


class OneStepMap:
    """F of the module docstring for a built scenario (:func:`mptc.scenarios.loader.build`)."""

    def __init__(self, built: RunSpec, t: float = 0.0) -> None:
        self.built, self.t = built, float(t)
        self.model = built.model
        self.sim = built.simulator
        self.controller = built.controller

    def torque(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        return joint_torques(self.controller.compute(q, v, t), self.model)

    def __call__(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self.sim.reset(q, v, self.t)
        return self.advance()

    def advance(self) -> tuple[np.ndarray, np.ndarray]:
        """One period from the simulator's current state at :attr:`t`, without a reset: the
        nominal loop as :func:`mptc.run.simulate` steps it (:func:`settle`). Returns copies."""
        sim = self.sim
        q0, v0 = sim.state()  # the plant's own reading of (q, v) (e.g. a normalised quaternion)
        tau = self.torque(q0, v0, self.t)
        staged = isinstance(sim, StageController)  # evaluates the controller inside a step
        if staged:
            saved, sim.controller = sim.controller, self.torque  # type: ignore[union-attr]
        try:
            sim.step(tau)
        finally:
            if staged:
                sim.controller = saved  # type: ignore[union-attr]
        q1, v1 = sim.state()
        return q1.copy(), v1.copy()


def linearise(built: RunSpec, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> np.ndarray:
    """A = dF/d(dq, v) (2 nv x 2 nv) at (q, v) by central differences (module docstring).
    The simulator is left reset at (q, v, t); the controller's solver counters are kept."""
    with _loop_kept(built, q, v, t):
        return _jacobian(built, q, v, t)


def _jacobian(built: RunSpec, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
    """:func:`linearise` without keeping the loop's state (its callers keep it)."""
    model = built.model.model
    F = OneStepMap(built, t)
    nv = model.nv
    A = np.empty((2 * nv, 2 * nv))
    q1, _ = F(q, v)  # the nominal period: also the ticks that learn (dynamics pass, laws)
    for i in range(2 * nv):
        cols = []
        for sign in (1.0, -1.0):
            dq, dv = np.zeros(nv), np.zeros(nv)
            if i < nv:
                dq[i] = sign * EPS_Q
            else:
                dv[i - nv] = sign * EPS_V
            qp, vp = F(pin.integrate(model, q, dq), v + dv)
            cols.append(np.concatenate((pin.difference(model, q1, qp), vp)))
        A[:, i] = (cols[0] - cols[1]) / (2.0 * (EPS_Q if i < nv else EPS_V))
    return A


def velocity_ringing(model: RobotModel, q: np.ndarray, v: np.ndarray) -> float:
    """[rad/s or m/s] how much the joint velocities ring from tick to tick over a window
    (q: ticks x nq, v: ticks x nv): the RMS of their second difference (smooth motion:
    ~ qddd dt^2), over the joints that do not rest on a position limit for most of the
    window (a gripper at its MuJoCo stop bounces there by itself)."""
    nb = model.n_base
    if v.shape[0] < 3:
        return 0.0
    iv, near = _on_limit(model, q)
    cols = np.ones(v.shape[1], dtype=bool)
    cols[:nb] = False
    cols[iv[near.mean(axis=0) > 0.5]] = False
    if not cols.any():
        return 0.0
    return float(np.sqrt(np.mean(np.diff(v[:, cols], n=2, axis=0) ** 2)))


def settle(
    built: RunSpec, duration: float = SETTLE_S, longest: float = MAX_SETTLE_S
) -> tuple[np.ndarray, np.ndarray, float]:
    """Run the nominal loop (no events; the simulator reset once, then stepped as
    :func:`mptc.run.simulate` steps it) ``duration`` s from the initial state, longer while
    its joint velocities ring (:func:`velocity_ringing` of the last :data:`RING_WINDOW_S` s
    beyond :data:`RINGING`: a large transient rings and dies out as the error shrinks) up to
    ``longest`` s (:data:`MAX_SETTLE_S`); returns (q, v, t) there. Raises
    :class:`~mptc.errors.StateError` when the loop diverges on the way (a non-finite state)
    or still rings at ``longest`` (a
    fast unstable mode that the torque limits bound: the loop vibrates at the sampling rate,
    where a linearisation would see saturated torques). A fast motion (a stiff reach) is not
    a sign of either: speed alone is not looked at."""
    F = OneStepMap(built)
    dt = float(built.simulator.dt)
    model = built.model
    q, v = built.q0, built.v0
    n_min = int(round(duration / dt))
    n_max = max(n_min, int(round(longest / dt)))
    w = max(3, int(round(RING_WINDOW_S / dt)))
    qs, vs = np.empty((n_max, model.nq)), np.empty((n_max, model.nv))
    ring = 0.0
    built.simulator.reset(q, v, 0.0)  # once: each period then starts where the last ended
    for k in range(n_max):
        F.t = k * dt
        q, v = F.advance()
        qs[k], vs[k] = q, v
        if not (np.isfinite(q).all() and np.isfinite(v).all()):
            raise StateError(f"the nominal loop diverged at t = {(k + 1) * dt:.4g} s")
        if k + 1 >= n_min and (k + 1 - n_min) % w == 0:
            ring = velocity_ringing(model, qs[k + 1 - w : k + 1], vs[k + 1 - w : k + 1])
            if ring <= RINGING:
                return q, v, (k + 1) * dt
    raise StateError(
        "running the nominal loop from the initial state, the joint velocities still ring "
        f"from tick to tick "
        f"at t = {n_max * dt:.3g} s (RMS second difference {ring:.3g} rad/s over "
        f"{w * dt:.3g} s, beyond {RINGING:g}): a fast unstable mode, growing or bounded by the "
        "torque limits"
    )


def _distance(
    model: RobotModel, a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]
) -> float:
    return float(np.linalg.norm(np.concatenate((pin.difference(model, a[0], b[0]), b[1] - a[1]))))


def confirm_growth(
    built: RunSpec, q: np.ndarray, v: np.ndarray, t: float, mode: np.ndarray, horizon: float
) -> float:
    """How much the loop's distance from its nominal run grows over ``horizon`` s when it
    starts :data:`CONFIRM_SIZE` away along ``mode`` (2 nv, tangent coordinates) at (q, v, t):
    the nonlinear check of a linearised unstable mode (inf when the perturbed loop diverges)."""
    model = built.model.model
    nv = model.nv
    d = np.real(mode)
    if not np.linalg.norm(d) > 0:
        d = np.imag(mode)
    d = CONFIRM_SIZE * d / np.linalg.norm(d)
    F = OneStepMap(built, t)
    dt = float(built.simulator.dt)
    nominal = (q, v)
    perturbed = (pin.integrate(model, q, d[:nv]), v + d[nv:])
    d0 = _distance(model, nominal, perturbed)
    for k in range(max(2, int(round(horizon / dt)))):
        F.t = t + k * dt
        nominal, perturbed = F(*nominal), F(*perturbed)
        if not (np.isfinite(perturbed[0]).all() and np.isfinite(perturbed[1]).all()):
            return math.inf
    return _distance(model, nominal, perturbed) / d0


def _on_limit(model: RobotModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(tangent indices, rows x joints bool): which actuated joints with a position range
    (lower < upper: a URDF joint without one reads 0..0) rest within :data:`LIMIT_HELD` of a
    limit at each row of q (rows x nq, or one q)."""
    lo, hi = np.asarray(model.position_lower, float), np.asarray(model.position_upper, float)
    ranged = np.flatnonzero(np.isfinite(lo) & np.isfinite(hi) & (lo < hi))
    rows = np.atleast_2d(q)
    x = np.array([model.joint_positions(r)[ranged] for r in rows]).reshape(len(rows), ranged.size)
    near = (x - lo[ranged] < LIMIT_HELD) | (hi[ranged] - x < LIMIT_HELD)
    return ranged + model.n_base, near


def held_by_limits(model: RobotModel, q: np.ndarray) -> list[int]:
    """Tangent indices of the actuated joints resting within :data:`LIMIT_HELD` of a position
    limit at q: the plant's range limit holds them (MuJoCo), not the controller, and the
    finite differences across that one-sided constraint are meaningless (a joint at its stop
    "bounces": z ~ -2), as a contact holds a foot."""
    iv, near = _on_limit(model, q)
    return [int(i) for i in iv[near[0]]]


def stability_at(
    built: RunSpec, q: np.ndarray, v: np.ndarray, t: float, threshold: float = UNSTABLE_RATE
) -> LoopStability:
    """:class:`LoopStability` of the loop linearised at (q, v, t) without the joints
    :func:`held_by_limits`, a linearisation growing faster than ``threshold`` [1/s] confirmed
    (or not) by the nonlinear loop (module docstring). The simulator is left reset at
    (q, v, t), the solver's counters kept."""
    with _loop_kept(built, q, v, t):
        return _stability_at(built, q, v, t, threshold)


def _stability_at(
    built: RunSpec, q: np.ndarray, v: np.ndarray, t: float, threshold: float = UNSTABLE_RATE
) -> LoopStability:
    """:func:`stability_at` without keeping the loop's state (its callers keep it)."""
    dt = float(built.simulator.dt)
    A = _jacobian(built, q, v, t)
    if not np.isfinite(A).all():
        nan = float("nan")
        return LoopStability(nan, nan, dt, 0, np.zeros(0), True, t, note="non-finite linearisation")
    nv = built.model.nv
    held = held_by_limits(built.model, q)
    held_names = [built.model.joint_names[i - built.model.n_base] for i in held]
    keep = np.setdiff1d(np.arange(2 * nv), np.concatenate((held, np.add(held, nv))).astype(int))
    A = A[np.ix_(keep, keep)]
    z, reduced = np.linalg.eig(A)
    modes = np.zeros((2 * nv, reduced.shape[1]), dtype=reduced.dtype)
    modes[keep] = reduced
    mag = np.abs(z)
    rho = float(mag.max()) if mag.size else 0.0
    rate = math.log(rho) / dt if rho > 0 else -math.inf
    grow = int((mag > math.exp(dt * threshold)).sum())
    growth, horizon = None, CONFIRM_S
    if rate > threshold:
        horizon = max(2 * dt, min(CONFIRM_S, math.log(CONFIRM_GROWTH) / rate))
        growth = confirm_growth(built, q, v, t, modes[:, int(np.argmax(mag))], horizon)
    unstable = growth is not None and math.log(max(growth, 1e-300)) >= 0.5 * rate * horizon
    return LoopStability(
        rho, rate, dt, grow, z, unstable, t, growth, horizon, held_names, threshold=threshold
    )


def loop_stability(built: RunSpec, settle_s: float = SETTLE_S) -> LoopStability:
    """:class:`LoopStability` of a built scenario, linearised after ``settle_s`` s of its
    nominal loop (:func:`settle`: a robot set on the floor settles into its contacts first;
    at the initial state itself a closing contact makes even the nonlinear confirmation
    meaningless). The simulator is left reset at the initial state, the controller's
    counters as they were."""
    return _guarded(built, lambda: settle(built, settle_s))


@dataclass(frozen=True)
class SupportPhase:
    """A single-support phase of a walk where :func:`single_support_stability` linearises:
    ``t`` [s] its middle, ``duration`` [s] its length, ``stance`` the support foot's sole
    frame (the only contact of the walk active then), ``swing`` the swinging one's and
    ``swing_tasks`` the tasks on it (held by its contact in double support, free now)."""

    t: float
    duration: float
    stance: str
    swing: str
    swing_tasks: tuple[str, ...] = ()

    @property
    def threshold(self) -> float:
        """[1/s] the growth rate beyond which the loop is unstable in this phase
        (:data:`SINGLE_SUPPORT_GROWTH`)."""
        return max(UNSTABLE_RATE, math.log(SINGLE_SUPPORT_GROWTH) / self.duration)


def single_support_phase(built: RunSpec) -> SupportPhase | None:
    """The middle of the first single-support phase of the walk's schedule (None: no walk, or
    the run ends before it)."""
    walk = built.walk
    if walk is None or walk.schedule.n_steps < 1:
        return None
    t0, t1 = walk.schedule.phase_interval("single", 0)
    t = 0.5 * (t0 + t1)
    if t > built.settings.duration:
        return None
    stance, swing = (
        walk.frames[walk.schedule.stance_side(0)],
        walk.frames[walk.schedule.swing_side(0)],
    )
    tasks = tuple(
        e.task.name
        for e in built.stack.entries
        if e.task.name in built.contact_held_tasks and getattr(e.task, "frame", None) == swing
    )
    return SupportPhase(t, t1 - t0, stance, swing, tasks)


def single_support_stability(built: RunSpec) -> tuple[SupportPhase, LoopStability] | None:
    """:class:`LoopStability` of a walk's loop in single support (:func:`single_support_phase`):
    the nominal loop runs the walk (its references and contact schedule, no events) from the
    initial state to the middle of the first single-support phase, where only the stance
    sole is a contact, and is linearised there (:func:`stability_at`), as
    :func:`loop_stability` does in the initial double support, with the phase's own threshold
    (:attr:`SupportPhase.threshold`). None for a scenario without a walk (or ending before
    its first step). A loop that diverges or rings on the way is unstable, said with the
    time."""
    phase = single_support_phase(built)
    if phase is None:
        return None
    run_to = partial(settle, built, phase.t, longest=phase.t)  # exactly to the middle
    return phase, _guarded(built, run_to, phase.threshold)


def _guarded(
    built: RunSpec,
    run_to: Callable[[], tuple[np.ndarray, np.ndarray, float]],
    threshold: float = UNSTABLE_RATE,
) -> LoopStability:
    """:func:`stability_at` the state ``run_to()`` reaches from the initial state (growth
    rates beyond ``threshold`` [1/s] count), the loop's state kept (:func:`_loop_kept`); a
    failure of the loop itself is an unstable verdict with its note, anything else "not
    estimated" with its note (said, not hidden)."""
    dt = float(built.simulator.dt)
    nan = float("nan")
    try:
        with _loop_kept(built, built.q0, built.v0, 0.0):
            q, v, t = run_to()
            return _stability_at(built, q, v, t, threshold)
    except (SolverError, StateError) as exc:  # the loop itself failed: unstable, said so
        note = f"{exc}"
        return LoopStability(nan, nan, dt, 0, np.zeros(0), True, note=note, threshold=threshold)
    except Exception as exc:  # anything else: not estimated, said, not hidden
        note = f"{type(exc).__name__}: {exc}"
        return LoopStability(nan, nan, dt, 0, np.zeros(0), False, note=note, threshold=threshold)


def unstable_message(loop: LoopStability, hints: list[Any]) -> str:
    """The text of the StabilityWarning of an unstable loop, with the tasks whose per-task
    estimate (:func:`mptc.gains.scenario_stability`) points at a cause."""
    what = loop.note if loop.note is not None else (
        f"growth rate {loop.growth_rate:.4g} 1/s at dt = {loop.dt:g} s (an error grows "
        f"e^(rate t)), confirmed on the loop itself"
    )  # fmt: skip
    cause = (
        "; tasks near or beyond their own limit: " + "; ".join(r.warning for r in hints)
        if hints
        else "; no task alone is near its limit: look at the coupling between tasks, the "
        "contacts, and the plant against the controller's model (armature, damping)"
    )
    return (
        f"the sampled closed loop is unstable ({what}){cause}. Lower the damping D (or K) of "
        "the light tasks, use damping_ratio, or a smaller simulator.dt"
    )


def settle_time(built: RunSpec) -> float:
    """[s] how long :func:`loop_stability` settles a built scenario: :data:`SETTLE_S`, or the
    run's duration when shorter (the run itself never gets further)."""
    return min(SETTLE_S, built.settings.duration)


def warn_if_unstable(built: RunSpec) -> LoopStability | None:
    """At the start of a run: when the per-task estimate (:func:`mptc.gains.scenario_stability`)
    flags a task, ask the closed loop (:func:`loop_stability`, settling at most the run's
    duration) and issue a :class:`mptc.gains.StabilityWarning` if it is unstable; returns it
    (None: no task flagged, the loop was not asked). Only then, because the check steps the
    run's own simulator for up to ~1 s of simulated time: ``mptc check`` always asks it."""
    from mptc.gains import StabilityWarning, scenario_stability

    hints = [r for r in scenario_stability(built) if r.warning is not None]
    if not hints:
        return None
    loop = loop_stability(built, settle_time(built))
    if loop.unstable:
        warnings.warn(unstable_message(loop, hints), StabilityWarning, stacklevel=2)
    return loop


__all__ = [
    "CONFIRM_GROWTH", "CONFIRM_S", "CONFIRM_SIZE", "EPS_Q", "EPS_V", "LIMIT_HELD",
    "MAX_SETTLE_S", "RINGING", "RING_WINDOW_S", "SETTLE_S", "SINGLE_SUPPORT_GROWTH", "UNSTABLE_RATE", "LoopStability",
    "OneStepMap", "SupportPhase", "confirm_growth", "held_by_limits", "linearise",
    "loop_stability", "settle", "settle_time", "single_support_phase", "single_support_stability",
    "stability_at", "unstable_message", "velocity_ringing", "warn_if_unstable",
]  # fmt: skip
