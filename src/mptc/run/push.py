"""Push-test sweeps (``push_test`` of a scenario): the largest impulse the robot survives."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from mptc.run.loop import simulate
from mptc.run.metrics import run_metrics
from mptc.run.outputs import RunResult, write
from mptc.run.recorders import Log
from mptc.scenarios.spec import PushTestSettings, RunSpec
from mptc.sim.events import ExternalWrench


def push_sweep(
    push: PushTestSettings,
    rebuild: Callable[[], RunSpec],
    out_dir: str | Path | None,
    progress: bool,
    plots: bool,
    label: str,
) -> RunResult:
    """Per direction of ``push`` (the spec's ``push_test``), one run per impulse [N s] (a
    force of impulse / duration on ``frame`` over [at, at + duration)) until the robot falls;
    ``rebuild()`` makes each trial's fresh run (:func:`mptc.scenarios.loader.build`).

    Metrics: those of the last run survived (of the first run if none was), plus
    ``largest_survived_push_Ns`` (minimum over the directions), ``push_directions`` and
    ``push_trials``; the log and files are that run's. Ctrl-C during a trial stops the sweep:
    that trial's partial run is written, marked ``"interrupted": true`` (with the trials
    finished so far), and :class:`~mptc.errors.RunInterrupted` is raised."""
    from mptc.run.api import finish

    trials: list[dict] = []
    per_direction: list[dict] = []
    kept: tuple[RunSpec, Log, dict] | None = None
    for direction in push.directions:
        survived = 0.0
        for impulse in push.impulses:
            built = rebuild()
            force = push.force(impulse, direction)
            built.schedule.events.append(
                ExternalWrench(
                    f"push_{impulse:g}Ns",
                    push.at,
                    push.at + push.duration,
                    push.frame,
                    np.concatenate((force, np.zeros(3))),
                )
            )
            log = simulate(built, progress, f"{label} push {impulse:g} Ns along {list(direction)}")
            if bool(log["interrupted"]):
                extra = {"push_trials": trials, "push_directions": per_direction}
                return finish(built, log, {}, True, out_dir, plots, extra)
            m = run_metrics(built, log, {})
            trials.append(
                {
                    "direction": list(direction),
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
        per_direction.append({"direction": list(direction), "largest_survived_push_Ns": survived})
    if kept is None:  # fell at the smallest push: keep that run's log
        kept = (built, log, m)
    built, log, metrics = kept
    metrics["largest_survived_push_Ns"] = min(d["largest_survived_push_Ns"] for d in per_direction)
    metrics["push_directions"] = per_direction
    metrics["push_trials"] = trials
    metrics["interrupted"] = False
    result = RunResult(built.scenario, built.controller_kind, built.weighting, metrics, log)
    if out_dir is not None:
        result.out_dir = write(result, built, Path(out_dir), plots)
    return result


__all__ = ["push_sweep"]
