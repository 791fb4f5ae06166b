"""Closed-loop runs: one loop over any :class:`~mptc.sim.base.Simulator`.

* :mod:`~mptc.run.loop` -- :func:`simulate`: events, controller tick, simulator step, record.
* :mod:`~mptc.run.recorders` -- what is logged per tick (state and Lyapunov analysis for every
  run; joint torques and references, contacts, walking for the runs that have them).
* :mod:`~mptc.run.metrics` -- metrics of a log (``metrics.json``).
* :mod:`~mptc.run.push` -- push-test sweeps.
* :mod:`~mptc.run.outputs` -- :class:`RunResult`, files (metrics.json, log.npz, plots,
  written atomically; :func:`read_run` reads a finished run back, checked), video / viewer.
* :mod:`~mptc.run.api` -- :func:`run`: a scenario by name or file, with its twin runs.
"""

from mptc.run.api import RunRecord, load_run, run, run_scenario
from mptc.run.loop import FrameCallback, simulate
from mptc.run.outputs import RunResult, read_run, write
from mptc.run.recorders import Log

__all__ = [
    "run",
    "run_scenario",
    "load_run",
    "RunRecord",
    "simulate",
    "RunResult",
    "write",
    "read_run",
    "Log",
    "FrameCallback",
]
