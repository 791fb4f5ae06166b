"""The bench helpers (bench/_timing.py) and the hooks bench/tick_breakdown.py times: no
timing is asserted here (timing targets live in bench/, never in timed tests)."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[1] / "bench"


@pytest.fixture(scope="module")
def timing():
    sys.path.insert(0, str(BENCH))
    try:
        yield importlib.import_module("_timing")
    finally:
        sys.path.remove(str(BENCH))


def test_summary_latency_keys(timing):
    a = np.arange(1.0, 1001.0)  # 1 .. 1000 us
    b = np.array([5000.0])
    r = timing.summary([a, b], [float(np.median(a)), 5000.0])
    all_ = np.concatenate([a, b])
    assert r["p50"] == r["median"] == pytest.approx(np.median(all_))
    assert r["p99"] == pytest.approx(np.percentile(all_, 99))
    assert r["max"] == 5000.0
    assert r["p90"] == pytest.approx(np.percentile(all_, 90))
    assert r["mean"] == pytest.approx(all_.mean())
    assert r["best_round_median"] == pytest.approx(np.median(a))
    assert r["n"] == 1001
    # the per-round medians default to the samples' own
    assert timing.summary([a, b])["best_round_median"] == pytest.approx(np.median(a))


def test_clean_env_drops_only_the_workaround_variables(timing):
    env = {"OPENBLAS_CORETYPE": "Haswell", "OPENBLAS_L2_SIZE": "512", "PATH": "/bin", "X": "1"}
    assert timing.clean_env(env) == {"PATH": "/bin", "X": "1"}


def test_blas_report_names_the_pools(timing):
    text = timing.blas_report()
    assert "nproc" in text and "BLAS pools" in text


def test_tick_breakdown_hooks_exist():
    """tick_breakdown.py wraps these; a rename here leaves a line of its table untimed."""
    import mptc.model as model_mod
    import mptc.stack as stack_mod
    from mptc import Controller, MPTCLaw, PostureTask, TaskStack, robots
    from mptc.solvers import QPSolver

    model = robots.load("talos_left_leg")
    task = PostureTask(model)
    assert callable(task.write_rows)
    assert callable(stack_mod.stacked_task_space)
    assert hasattr(stack_mod.StackedTerms, "__init__")
    assert hasattr(model_mod.CentroidalTerms, "__init__")
    for name in ("solve", "build", "actuation", "_contact_rows"):
        assert callable(getattr(QPSolver, name)), name
    stack = TaskStack(model)
    stack.add(task, MPTCLaw(10, 1))
    ctrl = Controller(stack)
    assert callable(ctrl.model.update) and callable(ctrl.stack.layout)
    assert callable(ctrl.solver.solve)


def test_solve_glue_parts_exist():
    """bench/solve_glue.py --breakdown wraps these: each exists on the QP solver, the
    pseudo-inverse solver, the weighting or its module (a rename drops a line)."""
    from mptc import robots
    from mptc.solvers import PinvSolver, QPSolver
    from mptc.weighting import Weighting

    model = robots.load("talos_left_leg")
    solvers = (QPSolver(model, []), PinvSolver(model))

    sys.path.insert(0, str(BENCH))
    try:
        parts = importlib.import_module("solve_glue").PARTS
    finally:
        sys.path.remove(str(BENCH))
    for owner, attr, _ in parts:
        if owner == "solver":
            assert any(callable(getattr(c, attr, None)) for c in solvers), attr
        elif owner == "weighting":
            assert callable(getattr(Weighting, attr)), attr
        else:
            assert callable(getattr(importlib.import_module(owner), attr)), (owner, attr)
