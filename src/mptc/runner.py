"""Deprecated location of the closed loop: use :mod:`mptc.run` (re-exported here)."""

from mptc.run import Log, RunResult, run, simulate, write

__all__ = ["run", "simulate", "RunResult", "write", "Log"]
