"""What a run leaves behind: :class:`RunResult`, the files of :func:`write` (metrics.json,
log.npz, PNG plots), :func:`read_run` (a finished run folder, checked) and the live
:class:`Display` (video and/or MuJoCo viewer).

Outputs are atomic: :func:`write` writes every file into a temporary folder next to the
target and moves them into place only when all are written. A new folder is renamed into
place in one step; an existing one has its ``metrics.json`` removed first and the new one
renamed in last, so at any moment the folder holds the previous complete run, the new
complete run, or no ``metrics.json`` (incomplete: :func:`read_run` refuses it; it checks
much more, :mod:`mptc.run.readback`).
``metrics.json`` and ``log.npz`` carry the same ``run_id``; ``metrics.json`` says
``"interrupted": true`` for a run stopped by Ctrl-C (what was simulated until then).
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mptc.errors import OutputPathError
from mptc.extras import needs
from mptc.run.readback import read_run
from mptc.run.recorders import Log, stack_leaves
from mptc.run.signals import interrupts_deferred
from mptc.scenarios.schema import Scenario
from mptc.scenarios.spec import RunSpec
from mptc.tasks import CartesianTask


@dataclass
class RunResult:
    """Metrics, the time-series log and where the files went (None when not written)."""

    scenario: Scenario
    controller: str
    weighting: str
    metrics: dict
    log: Log
    out_dir: Path | None = None


#: the plots :func:`write` may produce (a previous run's that the new run does not are removed)
PLOT_FILES = (
    "joints.png",
    "lyapunov.png",
    "torques.png",
    "com.png",
    "contacts.png",
    "walk_top.png",
    "foot_errors.png",
    "cartesian_errors.png",
)


def check_out_dir(out: str | Path, option: str = "--out") -> None:
    """Refuse, before a run starts, an output folder that cannot be written: the folders
    missing on the way are made, a probe folder is made in its parent (and a probe file in
    it when it exists), then all of them are removed again. An OutputPathError naming
    ``option`` and what to do otherwise (``/proc/x``, ``FILE/sub``, a read-only folder)."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise OutputPathError(option, out, "is a file; give a folder for the run's files")
    with _probed_parent(out, option) as parent:
        os.rmdir(tempfile.mkdtemp(prefix=f".{out.name}.probe-", dir=parent))
        if out.is_dir():  # the files are moved into it
            os.unlink(_probe_file(out, ".probe-"))


def check_out_file(path: str | Path, option: str) -> None:
    """Refuse, before a run starts, an output file (``--record``, ``--video``) that cannot be
    written: not a folder, and a probe file can be made next to it (the file is written
    there, atomically, at the end of the run); an OutputPathError naming ``option``."""
    path = Path(path)
    if path.is_dir():
        raise OutputPathError(option, path, "is a folder; give a file name")
    if path.exists() and not os.access(path, os.W_OK):
        raise OutputPathError(option, path, "is not writable; give a file you can write")
    with _probed_parent(path, option) as parent:
        os.unlink(_probe_file(parent, f".{path.name}.probe-"))


@contextmanager
def _probed_parent(path: Path, option: str) -> Iterator[Path]:
    """The parent folder of ``path``, made for the block when missing (and removed again
    after it, with every folder made on the way); OSErrors become OutputPathError."""
    parent = path.parent
    missing = []
    for p in [parent, *parent.parents]:
        if p.exists():
            if not p.is_dir():
                raise OutputPathError(
                    option,
                    path,
                    f"{p} is a file, so no folder can be made in it; give a path in a folder",
                )
            break
        missing.append(p)
    try:
        for p in reversed(missing):
            p.mkdir()
        yield parent
    except OSError as exc:
        raise OutputPathError(
            option,
            path,
            f"cannot be written ({exc.strerror or exc}); give a path in a folder you can write to",
        ) from None
    finally:
        for p in missing:  # deepest first
            try:
                p.rmdir()
            except OSError:
                pass


def _probe_file(folder: Path, prefix: str) -> str:
    """A new empty file in ``folder`` (its name): proof that files can be made there."""
    fd, name = tempfile.mkstemp(prefix=prefix, dir=folder)
    os.close(fd)
    return name


#: a partial folder of another machine (or of an older mptc, not named with its writer) is
#: removed when it is older than this [s]: no write of a run takes a day
STALE_PARTIAL_S = 24 * 3600.0


def _host_tag() -> str:
    import hashlib
    import socket

    return hashlib.sha1(socket.gethostname().encode()).hexdigest()[:8]


def _partial_prefix(out: Path) -> str:
    return f".{out.name}.partial-"


def _make_partial(out: Path) -> Path:
    """The temporary folder of :func:`write`: ``.NAME.partial-PID-HOST-RANDOM`` next to
    ``out`` (who writes it, for :func:`clean_partials`), made with os.mkdir so that it gets
    the user's umask like any folder (tempfile.mkdtemp would make it 0700)."""
    while True:
        tmp = (
            out.parent / f"{_partial_prefix(out)}{os.getpid()}-{_host_tag()}-{uuid.uuid4().hex[:8]}"
        )
        try:
            tmp.mkdir()
            return tmp
        except FileExistsError:  # pragma: no cover - 32 random bits
            continue


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    return True


def clean_partials(out: Path) -> list[Path]:
    """Remove the partial folders of ``out`` (``.NAME.partial-*``, left by a writer killed
    with SIGKILL) whose writer is dead: written on this machine by a process that no longer
    exists, or older than :data:`STALE_PARTIAL_S`. A live writer's folder is kept. Returns
    the folders removed."""
    import time

    removed: list[Path] = []
    prefix, host = _partial_prefix(out), _host_tag()
    try:
        candidates = [p for p in out.parent.iterdir() if p.name.startswith(prefix)]
    except OSError:
        return removed
    for p in candidates:
        parts = p.name[len(prefix) :].split("-")
        mine = len(parts) == 3 and parts[0].isdigit() and parts[1] == host
        try:
            old = time.time() - p.lstat().st_mtime > STALE_PARTIAL_S
        except OSError:
            continue
        if (mine and not _pid_alive(int(parts[0]))) or (not mine and old):
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p, ignore_errors=True)
                removed.append(p)
    return removed


def write(result: RunResult, built: RunSpec, out: Path, plots: bool = True) -> Path:
    """metrics.json, log.npz (the log plus task_names, joint_names, psi) and the PNG plots of
    one run into ``out``, atomically (see the module docstring): nothing in ``out`` changes
    until every file is written. Partial folders of ``out`` left by a killed writer are
    removed first (:func:`clean_partials`)."""
    out = Path(out)
    check_out_dir(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    clean_partials(out)
    tmp = _make_partial(out)
    try:
        _write_files(result, built, tmp, plots)
        with interrupts_deferred():
            _move_into_place(tmp, out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return out


def _move_into_place(tmp: Path, out: Path) -> None:
    if not out.exists():
        try:
            os.rename(tmp, out)  # the complete folder appears at once
            return
        except OSError:  # created meanwhile by someone else: move the files
            out.mkdir(parents=True, exist_ok=True)
    (out / "metrics.json").unlink(missing_ok=True)  # the folder is now incomplete
    new = {p.name for p in tmp.iterdir()}
    for name in PLOT_FILES:
        if name not in new:
            (out / name).unlink(missing_ok=True)
    for p in sorted(tmp.iterdir()):
        if p.name != "metrics.json":
            os.replace(p, out / p.name)
    os.replace(tmp / "metrics.json", out / "metrics.json")  # complete again, the new run


def _write_files(result: RunResult, built: RunSpec, out: Path, plots: bool) -> None:
    """The files of one run into the (temporary) folder ``out``; metrics.json last."""
    run_id = uuid.uuid4().hex
    metrics = result.metrics
    metrics["run_id"] = run_id
    metrics.setdefault("interrupted", False)
    # the rates of the log: how many rows and ticks duration_s allows (mptc.run.readback)
    metrics["dt_s"] = float(built.simulator.dt)
    metrics["log_dt_s"] = float(built.simulator.dt * built.settings.log_every)
    names = {
        "task_names": np.array([e.task.name for e in built.stack.entries]),
        "joint_names": np.array(built.model.joint_names),
        "psi": np.array([e.weight for e in built.stack.entries]),
        "cartesian_task_names": np.array(
            [t.name for t in stack_leaves(built.stack) if isinstance(t, CartesianTask)], dtype=str
        ),
    }
    arrays: dict[str, Any] = {**result.log, **names, "run_id": np.array(run_id)}
    np.savez_compressed(out / "log.npz", **arrays)
    if plots and len(result.log.get("t", ())) > 0:
        if metrics["interrupted"]:
            try:  # the plots of a partial run are a courtesy: never lose its metrics for them
                _write_plots(result, built, out, names)
            except Exception:  # noqa: BLE001
                pass
        else:
            _write_plots(result, built, out, names)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2, sort_keys=True) + "\n")


def _write_plots(result: RunResult, built: RunSpec, out: Path, names: dict) -> None:
    from mptc import plots as P
    from mptc.view.scene import cartesian_errors, cartesian_tasks

    title = f"{result.scenario.name} ({result.controller}, {result.weighting})"
    windows = built.schedule.windows()
    names = {**names, "effort_limit": built.model.effort_limit}
    if len(names["cartesian_task_names"]):
        axes = [t.axes for t in cartesian_tasks(built.stack)]
        errors = cartesian_errors(result.log, list(names["cartesian_task_names"]), axes)
        P.plot_cartesian_errors(result.log["t"], errors, out, title=title, windows=windows)
    if "wrench_meas" in result.log:  # a run with contacts
        contacts = [c.name for c in getattr(built.controller, "contacts", [])]
        P.plot_floating(result.log, names, out, contacts, title=title, windows=windows)
        if built.walk is not None:
            steps = list(built.walk.schedule.footsteps)
            P.plot_walking(result.log, out, steps, title=title, windows=windows)
    else:
        instants = built.schedule.instants()
        P.plot_run(result.log, names, out, title=title, windows=windows, instants=instants)


class Display:
    """Video and/or viewer of one run. MuJoCo runs show the simulator's own model; other
    simulators a MuJoCo model of the same robot whose state is set from the simulation."""

    def __init__(
        self, built: RunSpec, video: str | Path | None, view: bool, markers: bool = True
    ) -> None:
        with needs("video" if video else "sim"):
            from mptc.sim.mujoco_sim import MujocoSimulator
        from mptc.video import VideoRecorder, open_viewer
        from mptc.view.overlay import Overlay

        own = built.simulator
        self.mirror = not isinstance(own, MujocoSimulator)
        sim = own if isinstance(own, MujocoSimulator) else MujocoSimulator(built.model)
        self.sim = sim
        self.viewer = open_viewer(sim.model, sim.data) if view else None
        self.video = None
        #: targets, CoM, DCM and contact forces drawn in the video frames (mptc.view.overlay)
        self.overlay = Overlay(built) if (video and markers) else None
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
                title=f"{built.settings.name} ({built.controller_kind})",
            )

    def tick(self, t: float, q: np.ndarray, v: np.ndarray, info: dict) -> None:
        """Show the state (q, v) at time t [s], with the numbers of ``info`` in a video frame."""
        if self.mirror:
            import mujoco

            self.sim.reset(q, v, t)
            mujoco.mj_forward(self.sim.model, self.sim.data)
        if self.video is not None and self.video.due(t):
            shown = self.overlay.markers(t, q, v) if self.overlay is not None else None
            self.video.capture(t, "  ".join(f"{k} = {x:.3g}" for k, x in info.items()), shown)
        if self.viewer is not None:
            self.viewer.sync()

    def close(self) -> None:
        if self.video is not None:
            self.video.close()
        if self.viewer is not None:
            self.viewer.close()


__all__ = [
    "RunResult",
    "write",
    "read_run",
    "check_out_dir",
    "check_out_file",
    "clean_partials",
    "Display",
    "PLOT_FILES",
]
