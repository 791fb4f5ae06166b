"""Run a scenario by name or file: build, simulate, twin runs, metrics, files."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from mptc.errors import ConfigurationError, OutputPathError, RunInterrupted
from mptc.run.loop import simulate
from mptc.run.metrics import run_metrics
from mptc.run.outputs import Display, RunResult, check_out_dir, check_out_file, read_run, write
from mptc.run.push import push_sweep
from mptc.run.recorders import Log
from mptc.run.signals import terminate_as_interrupt
from mptc.scenarios import loader
from mptc.scenarios.spec import RunSpec


def run(
    name_or_path: str | Path | Mapping[str, Any],
    controller: str | None = None,
    weighting: str | None = None,
    out_dir: str | Path | None = None,
    progress: bool = True,
    plots: bool = True,
    overrides: list[str] | None = None,
    video: str | Path | None = None,
    view: bool = False,
    record: str | Path | None = None,
) -> RunResult:
    """Run a scenario (built-in name, file, or a mapping with a scenario file's keys), with its
    twin runs; write files if ``out_dir``. (:func:`run_scenario` is the same with
    Python-friendly defaults.)

    ``controller`` ("mptc" | "id" | "pdplus") and ``weighting`` override the file;
    ``overrides``: ``"dotted.key=value"`` edits of the file (see :func:`loader.load`);
    ``video``: an .mp4 path to render the run offscreen (:mod:`mptc.video`); ``view``: show
    it in MuJoCo's interactive viewer (needs a display); ``record``: an .rrd path to write a
    rerun recording of the run (:mod:`mptc.view.recording`, the ``view`` extra). A twin run
    (the scenario without one event) is simulated for every event a decoupling check names.

    Ctrl-C (KeyboardInterrupt) during a simulation keeps what was simulated: the metrics of
    it, marked ``"interrupted": true``, are written to ``out_dir`` and
    :class:`~mptc.errors.RunInterrupted` (a KeyboardInterrupt) is raised with the result;
    ``"interrupted": false`` otherwise. Files are written atomically
    (:func:`mptc.run.outputs.write`)."""
    scenario, file = loader.load(name_or_path, overrides)
    check_outputs(out_dir, video, record)
    built = loader.build(scenario, file, controller, weighting)
    from mptc.loop_stability import warn_if_unstable  # (it imports mptc.run's loop)

    warn_if_unstable(built)  # StabilityWarning when the sampled closed loop is unstable
    label = f"{built.settings.name} [{built.controller_kind}/{built.weighting}]"
    if built.push_test is not None:
        if video or view or record:
            raise ConfigurationError(
                "--video/--view/--record show one run; a push_test sweep makes many: remove "
                "push_test (--set push_test=null) and add an external_wrench event instead"
            )
        return push_sweep(
            built.push_test,
            lambda: loader.build(scenario, file, controller, weighting),
            out_dir,
            progress,
            plots,
            label,
        )
    recorder = None
    if record:
        from mptc.view.recording import RunRecorder

        recorder = RunRecorder(built, record)  # before the run: a bad path fails now
    show = Display(built, video, view) if (video or view) else None
    try:
        log = simulate(built, progress, label, show.tick if show else None)
    finally:
        if show is not None:
            show.close()
    if recorder is not None:
        recorder.close(log)  # also of an interrupted run: what was simulated
    interrupted = bool(log["interrupted"])
    twins: dict[str, Log] = {}
    for chk in built.checks:
        if chk.event in twins:
            continue
        if interrupted:  # not simulated: the check covers nothing
            twins[chk.event] = _no_rows(log)
            continue
        twin = loader.build(scenario, file, controller, weighting, without_event=chk.event)
        twins[chk.event] = simulate(twin, progress, f"{label} twin without {chk.event}")
        interrupted = bool(twins[chk.event]["interrupted"])
    return finish(built, log, twins, interrupted, out_dir, plots)


def check_outputs(
    out_dir: str | Path | None, video: str | Path | None, record: str | Path | None
) -> None:
    """Refuse, before anything is built or simulated, output paths that cannot be written
    (:func:`~mptc.run.outputs.check_out_dir`): an OutputPathError naming the option."""
    given = {"--out (out=)": out_dir, "--video (video=)": video, "--record (record=)": record}
    for option, value in given.items():
        if value is not None and not isinstance(value, (str, os.PathLike)):
            raise OutputPathError(option, repr(value), "is not a path; give a str or a Path")
    if out_dir is not None:
        check_out_dir(Path(out_dir), "--out (out=)")
    if video:
        check_out_file(video, "--video (video=)")
    if record:
        check_out_file(record, "--record (record=)")


def _no_rows(log: Log) -> Log:
    """A log with ``log``'s keys and no rows (a twin that was not simulated)."""
    return {k: (v[:0] if v.ndim else v) for k, v in log.items()}


def _names_only(built: RunSpec) -> dict:
    """The metrics of a run without one complete tick: its names only."""
    return {
        "scenario": built.settings.name,
        "controller": built.controller_kind,
        "weighting": built.weighting,
        "robot": built.settings.robot_label,
        "duration_s": 0.0,
    }


def interrupted_metrics(built: RunSpec, log: Log, twins: dict[str, Log]) -> dict:
    """The metrics of an interrupted run: those of what was simulated, or (no complete tick)
    the names of the run only."""
    try:
        return run_metrics(built, log, twins)
    except (IndexError, ValueError):  # no rows to reduce
        return _names_only(built)


def diverged_at_start_metrics(built: RunSpec, log: Log) -> dict:
    """A run that diverged before its first logged tick (issue 19: a torque offset or a
    sensor noise of 1e300): nothing to reduce, so the names, ``diverged: true`` and when,
    and every maximum of the log absent (a diverged run reports no passivity)."""
    return {
        **_names_only(built),
        "diverged": True,
        "diverged_at_s": float(log["diverged_at_s"]),
        "note": "the closed loop diverged before its first logged tick: no log rows, no "
        "metrics from them",
    }


def finish(
    built: RunSpec,
    log: Log,
    twins: dict[str, Log],
    interrupted: bool,
    out_dir: str | Path | None,
    plots: bool,
    extra: dict | None = None,
) -> RunResult:
    """Metrics (``"interrupted"`` set), the result, its files; raises RunInterrupted after
    writing when ``interrupted`` (a twin run cut short marks the run's log too)."""
    log["interrupted"] = np.array(interrupted)
    if interrupted:
        metrics = interrupted_metrics(built, log, twins)
    elif len(log["t"]) == 0 and np.isfinite(log["diverged_at_s"]):
        metrics = diverged_at_start_metrics(built, log)
    else:
        metrics = run_metrics(built, log, twins)
    metrics.update(extra or {})
    metrics["interrupted"] = interrupted
    if interrupted:
        metrics["interrupted_at_s"] = float(log["t"][-1]) if len(log["t"]) else 0.0
    result = RunResult(built.scenario, built.controller_kind, built.weighting, metrics, log)
    if out_dir is not None:
        result.out_dir = write(result, built, Path(out_dir), plots)
    if interrupted:
        raise RunInterrupted(result, result.out_dir)
    return result


def run_scenario(
    scenario: str | Path | Mapping[str, Any],
    overrides: Mapping[str, Any] | list[str] | None = None,
    out: str | Path | None = None,
    controller: str | None = None,
    weighting: str | None = None,
    progress: bool = False,
    plots: bool = True,
    video: str | Path | None = None,
    record: str | Path | None = None,
) -> RunResult:
    """Run a scenario from Python and return its :class:`RunResult` (``metrics``, ``log``).

    ``scenario``: a built-in name (``mptc list``), a YAML file path, or a dict with the keys
    of a scenario file (docs/scenarios.md). ``overrides``: ``{"dotted.key": value}`` (e.g.
    ``{"duration": 2.0, "simulator.plant.mass_scale": 1.1}``) or ``--set`` strings
    ``["duration=2"]``. ``out``: a folder for metrics.json, log.npz and plots (``plots``),
    None for nothing on disk. ``controller`` ("mptc" | "id" | "pdplus") and ``weighting``
    override the scenario's; ``video``: an .mp4 path (MuJoCo renderer); ``record``: an .rrd
    path (a rerun recording, :mod:`mptc.view.recording`). Errors in the
    scenario are :class:`~mptc.errors.ScenarioError` naming the key; numpy scalars and
    arrays are accepted wherever numbers and lists are. Output paths are checked before the
    run (:class:`~mptc.errors.OutputPathError`). In the main thread a SIGTERM stops the run
    as Ctrl-C does (:func:`mptc.run.signals.terminate_as_interrupt`)."""
    edits = loader.override_strings(overrides, "run_scenario overrides")
    _check_options(controller=controller, weighting=weighting, progress=progress, plots=plots)
    with terminate_as_interrupt():  # SIGTERM keeps the simulated part, as Ctrl-C does
        return run(
            scenario, controller, weighting, out, progress, plots, edits, video, record=record
        )


def _check_options(**options: object) -> None:
    """run_scenario's ``controller`` and ``weighting`` (a name or None) and its flags (True or
    False): anything else is a ConfigurationError, not a truth value read silently (a
    ``controller=0`` ran the file's controller)."""
    for key, value in options.items():
        flag = key in ("progress", "plots")
        if isinstance(value, (bool, np.bool_)) if flag else value is None or isinstance(value, str):
            continue
        want = "True or False" if flag else "a name (str) or None"
        if key == "controller":
            from mptc.scenarios.build_tasks import CONTROLLERS

            want += f" ({', '.join(CONTROLLERS)})"
        raise ConfigurationError(
            f"run_scenario {key}: {want}, got {type(value).__name__} {str(value)[:80]!r}"
        )


class RunRecord(NamedTuple):
    """A finished run read back from its folder: ``metrics`` (metrics.json) and ``log``
    (log.npz arrays; keys, shapes and units in docs/logs.md)."""

    metrics: dict
    log: dict[str, np.ndarray]


def load_run(folder: str | Path) -> RunRecord:
    """Read a run folder written by :func:`run_scenario` (``out=``) or ``mptc run --out``;
    an incomplete, damaged or interrupted run is a ConfigurationError saying so."""
    metrics, log = read_run(folder)
    return RunRecord(metrics, log)


__all__ = ["run", "run_scenario", "load_run", "RunRecord", "finish"]
