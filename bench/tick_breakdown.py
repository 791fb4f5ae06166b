"""Where a floating-base control tick goes, measured inside the closed loop.

Runs a MuJoCo scenario at 1 kHz (controller + MuJoCo step, no logging) and times the parts
of ``QPController.compute`` by wrapping them with timers: the model update, each task's
rows, the centroidal terms, the stacked task-space terms, the stacked rows in all, and in
the QP the actuation matrix U, the cost H, g, the contact rows and the daqp call. Prints the
p50 and p99 of each [us per call] over the ticks after a warm-up; a part whose function this
mptc does not have is listed as not timed. Parts nest (a task's rows include the centroidal terms
it asks for; the stacked rows include every task's rows and the task-space terms), and each
timer adds well under 1 us.

    python bench/tick_breakdown.py [--scenario talos-walk] [--duration 3]
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable

import numpy as np
from _timing import blas_report, calibration_ms, reexec_clean

import mptc.model as model_mod
import mptc.stack as stack_mod
from mptc import kernel
from mptc.scenarios import loader


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--scenario", default="talos-stand")
    ap.add_argument("--duration", type=float, default=3.0, help="simulated seconds")
    ap.add_argument("--controller", default="mptc")
    ap.add_argument("--keep-env", action="store_true", help="keep OPENBLAS_CORETYPE/_L2_SIZE")
    args = ap.parse_args()
    reexec_clean(args.keep_env)
    sc, f = loader.load(args.scenario, [f"duration={args.duration}"])
    built = loader.build(sc, f, args.controller)
    ctrl, sim = built.controller, built.simulator
    samples: dict[str, list[float]] = {}
    clock = time.perf_counter

    def timed(name: str, fn: Callable) -> Callable:
        out = samples.setdefault(name, [])

        def wrapper(*a, **k):
            t0 = clock()
            r = fn(*a, **k)
            out.append(clock() - t0)
            return r

        return wrapper

    missing: list[str] = []

    def wrap(obj: object, attr: str, name: str) -> None:
        """Replace obj.attr by its timed wrapper; note it when obj has no such attribute
        (the code under test was renamed: the breakdown then lacks that line)."""
        fn = getattr(obj, attr, None)
        if fn is None:
            missing.append(f"{getattr(obj, '__name__', type(obj).__name__)}.{attr}")
            return
        setattr(obj, attr, timed(name, fn))

    solver = ctrl.solver
    wrap(ctrl, "compute", f"{type(ctrl).__name__}.compute (the tick)")
    wrap(ctrl.model, "update", "  RobotModel.update (M^-1, C, tau_g, kinematics)")
    wrap(stack_mod.StackedTerms, "__init__", "  stacked rows, f_des (StackedTerms)")
    for e in ctrl.stack.entries:
        # Task.write_rows(model, t, out): an instance attribute shadows the method
        wrap(e.task, "write_rows", f"    rows of {e.task.name} ({type(e.task).__name__})")
    wrap(model_mod.CentroidalTerms, "__init__", "      centroidal terms (dccrba)")
    wrap(stack_mod, "stacked_task_space", "    task-space terms (Li, Mk, T, Qv), numpy path")
    if kernel.in_use():
        wrap(kernel, "stacked_terms", "    task-space terms and f_des, compiled kernel")
    wrap(solver, "solve", f"  {type(solver).__name__}.solve (H, g, constraints, solve)")
    if hasattr(solver, "build"):  # the QP solver
        wrap(solver, "build", "    QP build (U, H, g, contact rows)")
        wrap(solver, "actuation", "      U = [S^T, L^T] (contact generators L)")
        weighting = type(ctrl.stack.layout().weighting)
        wrap(weighting, "qp_cost", f"      H, g ({weighting.__name__}.qp_cost)")
        if kernel.in_use():
            wrap(kernel, "qp_cost_pwow", "        H, g (PWOW), compiled kernel")
            wrap(kernel, "qp_cost", "        H, g, compiled kernel")
        wrap(solver, "_contact_rows", "      contact rows")
        if getattr(solver, "backend", None) == "daqp":
            wrap(solver, "_daqp_solve", "    daqp.solve")
    sim.reset(built.q0, built.v0)
    n = int(round(args.duration / sim.dt))
    for i in range(n):
        q, v = sim.state()
        res = ctrl.compute(q, v, i * sim.dt)
        sim.step(res.tau_j)
    skip = min(300, n // 4)
    print(
        f"{args.scenario} ({args.controller}), {n} ticks, median per tick after {skip} warm-up "
        f"ticks; calibration loop {calibration_ms():.2f} ms (smaller = faster machine now)"
    )
    print(blas_report())
    print(f"{'p50':>8s} {'p99':>8s}  [us per call]")
    for name, x in samples.items():
        if x:
            per_tick = len(x) / n
            calls = f"  ({per_tick:.0f} calls per tick)" if per_tick > 1.5 else ""
            y = np.asarray(x[min(skip, len(x) - 1) :]) * 1e6
            print(f"{np.median(y):8.1f} {np.percentile(y, 99):8.1f}  {name}{calls}")
    if missing:
        print(f"not timed (no such attribute in this mptc): {', '.join(missing)}")
    print(
        f"command: python bench/tick_breakdown.py --scenario {args.scenario} "
        f"--duration {args.duration:g} --controller {args.controller}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
