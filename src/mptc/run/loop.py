"""The closed loop: one function for every simulator (:class:`mptc.sim.base.Simulator`).

Per tick k (t = k dt), from the simulator's state (q, v):

    instantaneous events due   VelocityJump -> sim.reset(q, v + delta, t); ReferenceChange
    res = controller.compute(q~, v~, t)               timed: ``tick_us``; q~, v~: the sensed
                                                      state (q, v unless simulator.sensor_noise)
    sim.step(tau_j)                                   windowed events act inside (sim.perturb)
    qdd = sim.acceleration()                          of the step, at (q, v)
    every ``log_every`` ticks: each recorder writes one row (:mod:`mptc.run.recorders`)

Ticks k = 0 .. round(duration / dt). The run stops early, and says when, if the controller or
the simulator raises a SolverError / StateError, qdd is not finite or a joint runs away
(faster than :func:`runaway_speeds`: saturated torques keep a diverging loop finite)
(``diverged_at_s``), or when a floating base falls below ``built.fall_height``. A KeyboardInterrupt (Ctrl-C,
SIGINT) stops it too: the log then holds the ticks completed before it and
``log["interrupted"]`` is True (a row being written when it arrived is dropped).

With sensor noise (:mod:`mptc.run.sensing`) the recorders get the true (q, v) and the model's
kinematics are recomputed at it before a row is written; the controller's own quantities
(task errors, V, commanded Lyapunov rates) are those of the sensed state it acted on.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from mptc.errors import ScenarioError, SolverError, StateError
from mptc.extras import needs
from mptc.model import RobotModel
from mptc.run.recorders import (
    Log,
    joint_torques,
    new_log,
    overlay,
    recorders_for,
    row_metadata,
    task_leaves,
)
from mptc.run.sensing import SensorNoise
from mptc.scenarios.spec import RunSpec
from mptc.sim.base import StageController
from mptc.sim.events import ReferenceChange, VelocityJump

with needs("cli"):
    from tqdm import tqdm

#: ``on_tick(t, q, v, overlay)``: called after every logged tick (videos, viewers); overlay
#: holds a few numbers of the tick to show (e.g. V, or the CoM error).
FrameCallback = Callable[[float, np.ndarray, np.ndarray, dict], None]


#: the largest log a run may allocate [bytes] (float64 rows, preallocated at the start)
MAX_LOG_BYTES = 2 * 1024**3


def log_size(built: RunSpec) -> tuple[int, int]:
    """(rows, floats per row) of the log of a built scenario (what :func:`simulate`
    preallocates)."""
    run = built.settings
    width = sum(int(np.prod(s)) for r in recorders_for(built) for s in r.shapes.values())
    return run.n_steps // run.log_every + 1, width


def check_log_size(built: RunSpec) -> None:
    """Refuse, before anything is allocated, a run whose log would exceed
    :data:`MAX_LOG_BYTES`; the ScenarioError names ``duration`` and the keys to change."""
    rows, width = log_size(built)
    size = rows * width * 8
    if size > MAX_LOG_BYTES:
        raise ScenarioError(
            f"the log of this run would take {size / 1024**3:.3g} GiB ({rows} rows of "
            f"{width} numbers), more than the cap of {MAX_LOG_BYTES / 1024**3:g} GiB: "
            "shorten duration, or log less often (log_every) or make simulator.dt larger",
            built.file,
            "duration",
        )


#: a joint moving this many times faster than its velocity limit has run away (a stiff
#: reach with the limits off whips a Panda joint to 10 times its limit and back: not this)
RUNAWAY_FACTOR = 100.0
#: [rad/s or m/s] the runaway speed of a joint without a velocity limit
RUNAWAY_SPEED = 1000.0


def runaway_speeds(model: RobotModel) -> np.ndarray:
    """Per actuated joint, the speed [rad/s or m/s] no physical run reaches: RUNAWAY_FACTOR
    times its velocity limit, or RUNAWAY_SPEED when the model has none."""
    lim = np.asarray(model.velocity_limit, float)
    ok = np.isfinite(lim) & (lim > 0) & (lim < 1e10)
    return np.where(ok, RUNAWAY_FACTOR * np.where(ok, lim, 0.0), RUNAWAY_SPEED)


def simulate(
    built: RunSpec,
    progress: bool = True,
    label: str = "",
    on_tick: FrameCallback | None = None,
) -> Log:
    """Closed-loop simulation of a built scenario (:func:`mptc.scenarios.loader.build`);
    returns the log (one row per logged tick, plus ``wall_time_s`` and ``diverged_at_s``).
    It reads the resolved spec only (``built.settings``: duration, log_every, sensor noise)."""
    run, model, ctrl, sim, sched = (
        built.settings,
        built.model,
        built.controller,
        built.simulator,
        built.schedule,
    )
    dt = sim.dt
    n_steps = run.n_steps
    every = run.log_every
    check_log_size(built)
    recorders = recorders_for(built)
    log = new_log(n_steps // every + 1, recorders)
    # tasks by name for reference changes: the tasks merged (FC-PTC) ones are made of first
    by_name = {leaf.name: leaf for e in built.stack.entries for leaf in task_leaves(e.task)}
    for e in built.stack.entries:
        by_name.setdefault(e.task.name, e.task)
    floating, fall_height = model.floating_base, built.fall_height
    tick_us = log["tick_us"]
    spec = run.sensor_noise
    noise = None if spec is None else SensorNoise(model, spec)
    if noise is not None and not noise.active:
        noise = None  # all-zero noise: the plain path, bit-identical to no sensor_noise key
    runaway, nb = runaway_speeds(model), model.n_base
    why = ""

    def controller(q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        if noise is not None:
            q, v = noise.sensed(q, v)
        return joint_torques(ctrl.compute(q, v, t), model)

    sim.perturb(sched.perturbations())
    sim.reset(built.q0, built.v0)
    staged = isinstance(sim, StageController)  # evaluates the controller inside a step
    if staged:
        saved, sim.controller = sim.controller, controller  # type: ignore[union-attr]
    bar = tqdm(
        total=n_steps + 1,
        desc=label or run.name,
        unit="tick",
        delay=1.0,
        disable=not progress,
        leave=False,
    )
    row = 0
    n_ticks = 0  # ticks computed (logged or not): every one is timed into ticks_all
    ticks_all = np.empty(n_steps + 1)
    diverged_at: float | None = None
    interrupted = False
    wall0 = time.perf_counter()
    try:
        for i in range(n_steps + 1):
            t = i * dt
            q, v = sim.state()
            for ev in sched.due(t, dt):
                if isinstance(ev, VelocityJump):
                    v = v.copy()
                    v[ev.v_idx] += ev.delta
                    sim.reset(q, v, t)
                    q, v = sim.state()
                elif isinstance(ev, ReferenceChange):
                    by_name[ev.task].set_reference(ev.reference_at(q))
            logged = i % every == 0
            if not logged and i == n_steps:
                break  # the last tick is not logged: nothing left to compute
            qs, vs = q, v
            if noise is not None:
                noise.sample()
                qs, vs = noise.sensed(q, v)
            t0 = time.perf_counter()
            try:
                res = ctrl.compute(qs, vs, t)
                tick = (time.perf_counter() - t0) * 1e6
                ticks_all[n_ticks] = tick
                n_ticks += 1
                sim.step(joint_torques(res, model))
            except (SolverError, StateError):
                diverged_at = t  # an honest outcome of the run: reported, not hidden
                break
            qdd = sim.acceleration()
            if not math.isfinite(float(qdd.sum())):
                diverged_at = t
                break
            if (np.abs(v[nb:]) > runaway).any():
                j = int(np.argmax(np.abs(v[nb:]) / runaway))
                why = (
                    f"joint {model.joint_names[j]} at {abs(v[nb + j]):.4g} rad/s or m/s, "
                    f"beyond {runaway[j]:.4g}; "
                )
                diverged_at = t
                break
            if logged:
                if noise is not None:
                    model.update(q, v)  # the logs and metrics describe the true state
                for r in recorders:
                    r.record(log, row, t, q, v, qdd, res)
                tick_us[row] = tick  # a StateRecorder key, measured here
                if on_tick is not None:
                    on_tick(t, q, v, overlay(recorders, log, row))
                row += 1
            bar.update(1)
            if floating and q[2] < fall_height:  # fallen: nothing more to learn from this run
                break
    except KeyboardInterrupt:
        interrupted = True  # keep the rows completed so far (row counts only finished ones)
    finally:
        bar.close()
        if staged:
            sim.controller = saved  # type: ignore[union-attr]
    wall = time.perf_counter() - wall0
    for k in list(log):
        log[k] = log[k][:row]
    log["wall_time_s"] = np.array(wall)
    # every tick's time, also of the ticks between logged rows (controller_tick_p99_us)
    log["tick_us_all"] = ticks_all[:n_ticks].copy()
    log.update(row_metadata(built.stack))
    log["diverged_at_s"] = np.array(np.nan if diverged_at is None else diverged_at)
    log["interrupted"] = np.array(interrupted)
    if interrupted:
        t_end = float(log["t"][-1]) if row else 0.0
        tqdm.write(f"{label or run.name}: interrupted at t = {t_end:.4f} s ({row} ticks logged)")
    if diverged_at is not None:
        tqdm.write(
            f"{label or run.name}: the closed loop diverged at t = {diverged_at:.4f} s "
            f"({why}stiff gains for simulator.dt = {dt} s? see `mptc check`); metrics cover "
            "the run until then, its Lyapunov maxima are null"
        )
    return log


__all__ = ["simulate", "FrameCallback", "Log"]
