"""Helpers the test modules share (not fixtures: some run at import, for parametrisation)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

from mptc import robots
from mptc.model import RobotModel

BENCH = Path(__file__).parents[1] / "bench"


def load_bench(name: str) -> ModuleType:
    """bench/NAME.py as the module NAME, loaded once per session (kept in sys.modules: its
    dataclasses look it up, and bench scripts import each other by that name)."""
    path = BENCH / f"{name}.py"
    loaded = sys.modules.get(name)
    if loaded is not None and Path(str(getattr(loaded, "__file__", ""))) == path:
        return loaded
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module


def erd_robot(rel: str, *, floating_base: bool = False) -> RobotModel:
    """The example-robot-data file ``rel`` (relative to :func:`mptc.robots.robots_dir`)."""
    return robots.load(str(robots.robots_dir() / rel), floating_base=floating_base)
