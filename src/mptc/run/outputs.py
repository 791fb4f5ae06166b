"""What a run leaves behind: :class:`RunResult`, the files of :func:`write` (metrics.json,
log.npz, PNG plots) and the live :class:`Display` (video and/or MuJoCo viewer)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mptc.run.recorders import Log
from mptc.scenarios.schema import Scenario


@dataclass
class RunResult:
    """Metrics, the time-series log and where the files went (None when not written)."""

    scenario: Scenario
    controller: str
    weighting: str
    metrics: dict
    log: Log
    out_dir: Path | None = None


def write(result: RunResult, built: Any, out: Path, plots: bool = True) -> Path:
    """metrics.json, log.npz (the log plus task_names, joint_names, psi) and the PNG plots of
    one run into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "metrics.json").write_text(json.dumps(result.metrics, indent=2, sort_keys=True) + "\n")
    names = {
        "task_names": np.array([e.task.name for e in built.stack.entries]),
        "joint_names": np.array(built.model.joint_names),
        "psi": np.array([e.weight for e in built.stack.entries]),
    }
    arrays: dict[str, Any] = {**result.log, **names}
    np.savez_compressed(out / "log.npz", **arrays)
    if not plots:
        return out
    from mptc import plots as P

    title = f"{result.scenario.name} ({result.controller}, {result.weighting})"
    windows = built.schedule.windows()
    if "wrench_meas" in result.log:  # a run with contacts
        contacts = [c.name for c in getattr(built.controller, "contacts", [])]
        P.plot_floating(result.log, names, out, contacts, title=title, windows=windows)
        if built.walk is not None:
            steps = list(built.walk.schedule.footsteps)
            P.plot_walking(result.log, out, steps, title=title, windows=windows)
    else:
        instants = built.schedule.instants()
        P.plot_run(result.log, names, out, title=title, windows=windows, instants=instants)
    return out


class Display:
    """Video and/or viewer of one run. MuJoCo runs show the simulator's own model; other
    simulators a MuJoCo model of the same robot whose state is set from the simulation."""

    def __init__(self, built: Any, video: str | Path | None, view: bool) -> None:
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
        """Show the state (q, v) at time t [s], with the numbers of ``info`` in a video frame."""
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


__all__ = ["RunResult", "write", "Display"]
