"""Run a scenario: closed-loop simulation, per-tick Lyapunov log, twin runs, metrics, files."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from mptc import lyapunov
from mptc.errors import ConfigurationError, SolverError, StateError
from mptc.metrics import compute_metrics
from mptc.model import RobotModel
from mptc.scenarios import loader
from mptc.scenarios.schema import Scenario
from mptc.sim.events import ReferenceChange, VelocityJump
from mptc.tasks import JointTask

Log = dict[str, np.ndarray]


@dataclass
class RunResult:
    """Metrics, the time-series log and where the files went (None when not written)."""

    scenario: Scenario
    controller: str
    weighting: str
    metrics: dict
    log: Log
    out_dir: Path | None = None


FrameCallback = Callable[[float, np.ndarray, np.ndarray, dict], None]


def simulate(
    built: loader.Built,
    progress: bool = True,
    label: str = "",
    on_tick: FrameCallback | None = None,
) -> Log:
    """Closed-loop simulation of a built scenario; returns the log (one row per logged step).

    ``on_tick(t, q, v, metrics)`` is called after every logged step (videos, viewers)."""
    sc, model, ctrl, sim, sched = (
        built.scenario,
        built.model,
        built.controller,
        built.simulator,
        built.schedule,
    )
    dt = sim.dt
    n_steps = int(round(sc.duration / dt))
    every = sc.log_every
    n_log = n_steps // every + 1
    nt = len(built.stack.entries)
    nv, na, nb = model.nv, model.n_act, model.n_base
    log = new_log(n_log, model, nt, {"tau_cmd": (na,), "tau_applied": (nv,), "joint_ref": (na,)})
    leaves = [leaf for e in built.stack.entries for leaf in _leaves(e.task)]
    joint_tasks = [t for t in leaves if isinstance(t, JointTask)]
    by_name = {t.name: t for t in leaves}

    def torque(q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        return ctrl.compute(q, v, t).tau

    q, v = built.q0.copy(), built.v0.copy()
    bar = tqdm(
        total=n_steps,
        desc=label or sc.name,
        unit="step",
        delay=1.0,
        disable=not progress,
        leave=False,
    )
    row = 0
    diverged_at: float | None = None
    wall0 = time.perf_counter()
    for i in range(n_steps + 1):
        t = i * dt
        for ev in sched.due(t, dt):
            if isinstance(ev, VelocityJump):
                v = v.copy()
                v[ev.v_idx] += ev.delta
            elif isinstance(ev, ReferenceChange):
                by_name[ev.task].set_reference(ev.reference)
        t0 = time.perf_counter()
        try:
            if not (np.isfinite(q).all() and np.isfinite(v).all()):
                raise SolverError("non-finite state")
            res = ctrl.compute(q, v, t)
        except (SolverError, StateError):
            diverged_at = t  # an honest outcome of the run: reported, not hidden
            break
        tick = (time.perf_counter() - t0) * 1e6
        if i == n_steps and i % every:
            break
        try:
            if i == n_steps:
                qdd = sim.acceleration(q, v, res.tau + sim.disturbance(q, v, t))
                q_next = v_next = None
            else:
                q_next, v_next, qdd = sim.step(q, v, t, res.tau, torque)
        except (SolverError, StateError):
            diverged_at = t
            break
        if not np.isfinite(qdd).all():
            diverged_at = t
            break
        if i % every == 0:
            log_tick(log, row, t, q, v, qdd, res)
            if on_tick is not None:
                on_tick(t, q, v, {"V": log["V"][row]})
            log["tau_cmd"][row] = res.tau[nb:]
            log["tau_applied"][row] = res.tau + sim.disturbance(q, v, t)
            jr = np.full(na, np.nan)
            for jt in joint_tasks:
                jr[jt.v_idx - nb] = jt.reference(t)[0]
            log["joint_ref"][row] = jr
            log["tick_us"][row] = tick
            log["regularization"][row] = res.regularization
            row += 1
        if q_next is None or v_next is None:
            break
        q, v = q_next, v_next
        bar.update(1)
    bar.close()
    wall = time.perf_counter() - wall0
    for k in list(log):
        log[k] = log[k][:row]
    log["wall_time_s"] = np.array(wall)
    log["diverged_at_s"] = np.array(np.nan if diverged_at is None else diverged_at)
    if diverged_at is not None:
        tqdm.write(
            f"{label or sc.name}: the closed loop diverged at t = {diverged_at:.4f} s "
            f"(stiff gains for simulator.dt = {dt} s?); metrics cover the run until then"
        )
    return log


def new_log(
    n_rows: int, model: RobotModel, n_tasks: int, extra: dict[str, tuple[int, ...]] | None = None
) -> Log:
    """Zeroed log arrays for ``n_rows`` ticks: the keys :func:`log_tick` writes, the tick time
    and the regularisation, plus ``extra`` (key -> shape of one row)."""
    shapes: dict[str, tuple[int, ...]] = {
        "q": (model.nq,),
        "v": (model.nv,),
        "qdd": (model.nv,),
        "V_k": (n_tasks,),
        "task_error": (n_tasks,),
    }
    for k in (
        "t",
        "task_force_cmd_err",
        "V",
        "Vdot_des",
        "Vdot_cmd_err",
        "Vdot_cmd",
        "Vdot",
        "Vdot_real",
        "tick_us",
        "regularization",
    ):
        shapes[k] = ()
    shapes.update(extra or {})
    return {k: np.zeros((n_rows, *shape)) for k, shape in shapes.items()}


def log_tick(
    log: Log, row: int, t: float, q: np.ndarray, v: np.ndarray, qdd: np.ndarray, res: object
) -> None:
    """Row ``row`` of the state and the Lyapunov analysis (eqs. 26-33) of one control tick;
    ``qdd`` are the simulated accelerations the actual Vdot is computed from."""
    ly = res.lyapunov  # type: ignore[attr-defined]
    tau = res.tau  # type: ignore[attr-defined]
    st = getattr(res, "stacked_terms", None)
    log["t"][row] = t
    log["q"][row], log["v"][row], log["qdd"][row] = q, v, qdd
    if st is not None:  # the same values from the stacked rows, in fewer numpy calls
        vdot = lyapunov.actual_rate_stacked(st, qdd, v)
        log["task_error"][row] = np.sqrt((st.x_err * st.x_err).dot(st.S))
        log["task_force_cmd_err"][row] = np.abs(st.f_passive - st.ts.T.dot(tau)).max()
    else:
        tasks = res.tasks  # type: ignore[attr-defined]
        vdot = lyapunov.actual_rate(tasks, qdd, v)
        log["task_error"][row] = [np.linalg.norm(tt.ev.x_err) for tt in tasks]
        log["task_force_cmd_err"][row] = max(
            float(np.abs(tt.f_passive - tt.ts.T.dot(tau)).max()) for tt in tasks
        )
    log["V_k"][row], log["V"][row] = ly.V_k, ly.V
    log["Vdot_des"][row], log["Vdot_cmd_err"][row] = ly.Vdot_des, ly.Vdot_cmd_err
    log["Vdot_cmd"][row], log["Vdot"][row] = ly.Vdot_cmd, vdot
    log["Vdot_real"][row] = vdot - ly.Vdot_cmd


def _leaves(task: object) -> list:
    """The task itself, or the tasks a merged (FC-PTC) task is made of."""
    sub = getattr(task, "tasks", None)
    return [task] if sub is None else [leaf for t in sub for leaf in _leaves(t)]


def run(
    name_or_path: str,
    controller: str | None = None,
    weighting: str | None = None,
    out_dir: str | Path | None = None,
    progress: bool = True,
    plots: bool = True,
    overrides: list[str] | None = None,
    video: str | Path | None = None,
    view: bool = False,
) -> RunResult:
    """Run a scenario (built-in name or file), with its twin runs; write files if ``out_dir``.

    ``overrides``: ``"dotted.key=value"`` edits of the file (see :func:`loader.load`);
    ``video``: an .mp4 path to render the run offscreen (:mod:`mptc.video`); ``view``: show
    it in MuJoCo's interactive viewer (needs a display)."""
    scenario, file = loader.load(name_or_path, overrides)
    built = loader.build(scenario, file, controller, weighting)
    label = f"{scenario.name} [{built.controller_kind}/{built.weighting}]"
    if scenario.push_test is not None:
        if video or view:
            raise ConfigurationError(
                "--video/--view show one run; a push_test sweep makes many: remove push_test "
                "(--set push_test=null) and add an external_wrench event instead"
            )
        return _push_sweep(scenario, file, controller, weighting, out_dir, progress, plots, label)
    show = _Show(built, video, view) if (video or view) else None
    try:
        log = _simulate(built, progress, label, show.tick if show else None)
    finally:
        if show is not None:
            show.close()
    twins = {}
    for chk in scenario.decoupling_checks:
        if chk.event not in twins:
            twin = loader.build(scenario, file, controller, weighting, without_event=chk.event)
            twins[chk.event] = _simulate(twin, progress, f"{label} twin without {chk.event}")
    metrics = _metrics(built, log, twins)
    result = RunResult(built.scenario, built.controller_kind, built.weighting, metrics, log)
    if out_dir is not None:
        result.out_dir = write(result, built, Path(out_dir), plots)
    return result


def _simulate(
    built: loader.Built, progress: bool, label: str, on_tick: FrameCallback | None = None
) -> Log:
    if built.scenario.simulator.type == "mujoco":
        from mptc.runner_mujoco import simulate_mujoco

        return simulate_mujoco(built, progress, label, on_tick)
    return simulate(built, progress, label, on_tick)


class _Show:
    """Video and/or viewer of one run. MuJoCo runs show the simulator's own model; Pinocchio
    runs a MuJoCo model of the same robot whose state is set from the simulation."""

    def __init__(self, built: loader.Built, video: str | Path | None, view: bool) -> None:
        from mptc.sim.mujoco_sim import MujocoSimulator
        from mptc.video import VideoRecorder, open_viewer

        sim = built.simulator
        self.mirror = not isinstance(sim, MujocoSimulator)
        if self.mirror:
            sim = MujocoSimulator(built.model)
        self.sim = sim
        self.viewer = open_viewer(sim.model, sim.data) if view else None
        self.video = None
        if video:
            lookat = None
            if not built.model.floating_base:  # look at the middle of the moving chain
                import mujoco

                sim.reset(built.q0, built.v0)
                mujoco.mj_forward(sim.model, sim.data)
                tip = sim.data.xpos[sim.model.nbody - 1]
                lookat = 0.5 * (sim.data.xpos[sim.info.root_body] + tip)
            self.video = VideoRecorder(
                sim.model,
                sim.data,
                video,
                track_body=sim.info.root_body,
                distance=3.0 if lookat is None else 1.8,
                lookat=lookat,
                title=f"{built.scenario.name} ({built.controller_kind})",
            )

    def tick(self, t: float, q: np.ndarray, v: np.ndarray, info: dict) -> None:
        if self.mirror:
            import mujoco

            self.sim.reset(q, v, t)
            mujoco.mj_forward(self.sim.model, self.sim.data)
        if self.video is not None:
            self.video.capture(t, "  ".join(f"{k} = {x:.3g}" for k, x in info.items()))
        if self.viewer is not None:
            self.viewer.sync()

    def close(self) -> None:
        if self.video is not None:
            self.video.close()
        if self.viewer is not None:
            self.viewer.close()


def _metrics(built: loader.Built, log: Log, twins: dict) -> dict:
    m = compute_metrics(built, log, twins)
    if built.scenario.simulator.type == "mujoco":
        from mptc.runner_mujoco import floating_metrics

        m.update(floating_metrics(built, log))
        m["realtime_factor"] = (
            m["simulated_s"] / float(log["wall_time_s"]) if float(log["wall_time_s"]) > 0 else None
        )
    return m


def _push_sweep(
    scenario: Scenario,
    file: str,
    controller: str | None,
    weighting: str | None,
    out_dir: str | Path | None,
    progress: bool,
    plots: bool,
    label: str,
) -> RunResult:
    """Per direction of ``scenario.push_test``, one run per impulse until the robot falls."""
    from mptc.sim.events import ExternalWrench

    pt = scenario.push_test
    assert pt is not None
    trials = []
    per_direction = []
    kept: tuple[loader.Built, Log, dict] | None = None
    for raw in pt.directions:
        direction = np.asarray(raw, float) / np.linalg.norm(raw)
        survived = 0.0
        for impulse in pt.impulses:
            built = loader.build(scenario, file, controller, weighting)
            force = impulse / pt.duration * direction
            built.model.frame_id(pt.frame)
            built.schedule.events.append(
                ExternalWrench(
                    f"push_{impulse:g}Ns",
                    pt.at,
                    pt.at + pt.duration,
                    pt.frame,
                    np.concatenate((force, np.zeros(3))),
                )
            )
            log = _simulate(
                built, progress, f"{label} push {impulse:g} Ns along {direction.tolist()}"
            )
            m = _metrics(built, log, {})
            trials.append(
                {
                    "direction": direction.tolist(),
                    "impulse_Ns": impulse,
                    "force_N": float(np.linalg.norm(force)),
                    "fell": m["fell"],
                    "max_com_error_m": m["max_com_error_m"],
                }
            )
            if m["fell"]:
                break
            survived = impulse
            kept = (built, log, m)
        per_direction.append(
            {"direction": direction.tolist(), "largest_survived_push_Ns": survived}
        )
    if kept is None:  # fell at the smallest push: keep that run's log
        kept = (built, log, m)
    built, log, metrics = kept
    metrics["largest_survived_push_Ns"] = min(d["largest_survived_push_Ns"] for d in per_direction)
    metrics["push_directions"] = per_direction
    metrics["push_trials"] = trials
    result = RunResult(built.scenario, built.controller_kind, built.weighting, metrics, log)
    if out_dir is not None:
        result.out_dir = write(result, built, Path(out_dir), plots)
    return result


def write(result: RunResult, built: loader.Built, out: Path, plots: bool = True) -> Path:
    """metrics.json, log.npz and the PNG plots of one run into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "metrics.json").write_text(json.dumps(result.metrics, indent=2, sort_keys=True) + "\n")
    names = {
        "task_names": np.array([e.task.name for e in built.stack.entries]),
        "joint_names": np.array(built.model.joint_names),
        "psi": np.array([e.weight for e in built.stack.entries]),
    }
    arrays: dict[str, Any] = {**result.log, **names}
    np.savez_compressed(out / "log.npz", **arrays)
    if plots and result.scenario.simulator.type == "mujoco":
        from mptc import plots as P

        title = f"{result.scenario.name} ({result.controller}, {result.weighting})"
        P.plot_floating(
            result.log,
            names,
            out,
            [c.name for c in built.controller.contacts],
            title=title,
            windows=built.schedule.windows(),
        )
        if built.walk is not None:
            P.plot_walking(
                result.log,
                out,
                list(built.walk.schedule.footsteps),
                title=title,
                windows=built.schedule.windows(),
            )
    elif plots:
        from mptc import plots as P

        P.plot_run(
            result.log,
            names,
            out,
            title=f"{result.scenario.name} ({result.controller}, {result.weighting})",
            windows=built.schedule.windows(),
            instants=built.schedule.instants(),
        )
    return out
