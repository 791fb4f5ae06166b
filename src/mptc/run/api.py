"""Run a scenario by name or file: build, simulate, twin runs, metrics, files."""

from __future__ import annotations

from pathlib import Path

from mptc.errors import ConfigurationError
from mptc.run.loop import simulate
from mptc.run.metrics import run_metrics
from mptc.run.outputs import Display, RunResult, write
from mptc.run.push import push_sweep
from mptc.run.recorders import Log
from mptc.scenarios import loader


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

    ``controller`` ("mptc" | "id" | "pdplus") and ``weighting`` override the file;
    ``overrides``: ``"dotted.key=value"`` edits of the file (see :func:`loader.load`);
    ``video``: an .mp4 path to render the run offscreen (:mod:`mptc.video`); ``view``: show
    it in MuJoCo's interactive viewer (needs a display). A twin run (the scenario without one
    event) is simulated for every event a decoupling check names."""
    scenario, file = loader.load(name_or_path, overrides)
    built = loader.build(scenario, file, controller, weighting)
    label = f"{scenario.name} [{built.controller_kind}/{built.weighting}]"
    if scenario.push_test is not None:
        if video or view:
            raise ConfigurationError(
                "--video/--view show one run; a push_test sweep makes many: remove push_test "
                "(--set push_test=null) and add an external_wrench event instead"
            )
        return push_sweep(scenario, file, controller, weighting, out_dir, progress, plots, label)
    show = Display(built, video, view) if (video or view) else None
    try:
        log = simulate(built, progress, label, show.tick if show else None)
    finally:
        if show is not None:
            show.close()
    twins: dict[str, Log] = {}
    for chk in scenario.decoupling_checks:
        if chk.event not in twins:
            twin = loader.build(scenario, file, controller, weighting, without_event=chk.event)
            twins[chk.event] = simulate(twin, progress, f"{label} twin without {chk.event}")
    metrics = run_metrics(built, log, twins)
    result = RunResult(built.scenario, built.controller_kind, built.weighting, metrics, log)
    if out_dir is not None:
        result.out_dir = write(result, built, Path(out_dir), plots)
    return result


__all__ = ["run"]
