"""Where a floating-base control tick goes, measured inside the closed loop.

Runs a MuJoCo scenario at 1 kHz (controller + MuJoCo step, no logging) and times the parts
of ``QPController.compute`` by wrapping them with timers: the model update, each task's
rows, the centroidal terms, the stacked task-space terms, the stacked rows in all, and in
the QP the actuation matrix U, the contact rows and the daqp call. Prints the median of each
[us] over the ticks after a warm-up. Parts nest (a task's rows include the centroidal terms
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
from _timing import calibration_ms

import mptc.model as model_mod
import mptc.stack as stack_mod
from mptc import kernel
from mptc.scenarios import loader


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--scenario", default="talos-stand")
    ap.add_argument("--duration", type=float, default=3.0, help="simulated seconds")
    ap.add_argument("--controller", default="mptc")
    args = ap.parse_args()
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

    ctrl.compute = timed("QPController.compute (the tick)", ctrl.compute)
    ctrl.model.update = timed("  RobotModel.update (M^-1, C, tau_g, kinematics)", ctrl.model.update)
    stack_mod.StackedTerms.__init__ = timed(
        "  stacked rows, f_des and W (StackedTerms)", stack_mod.StackedTerms.__init__
    )
    for e in ctrl.stack.entries:
        name = f"    rows of {e.task.name} ({type(e.task).__name__})"
        if e.task._append_rows is not None:
            e.task._append_rows = timed(name, e.task._append_rows)
    model_mod.CentroidalTerms.__init__ = timed(
        "      centroidal terms (dccrba)", model_mod.CentroidalTerms.__init__
    )
    stack_mod.stacked_task_space = timed(
        "    task-space terms (Li, Mk, T, Qv), numpy path", stack_mod.stacked_task_space
    )
    if kernel.in_use():
        kernel.stacked_terms = timed(
            "    task-space terms and f_des, compiled kernel", kernel.stacked_terms
        )
        kernel.qp_cost_pwow = timed("    H, g (PWOW), compiled kernel", kernel.qp_cost_pwow)
    qp = ctrl.qp
    qp.solve_stacked = timed("  QP (H, g, constraints, solve)", qp.solve_stacked)
    qp._actuation = timed("    U = [S^T, L^T] (numpy path)", qp._actuation)
    qp._contact_rows_L = timed("    contact generators L", qp._contact_rows_L)
    qp._contact_rows = timed("    contact rows", qp._contact_rows)
    qp._daqp_solve = timed("    daqp.solve", qp._daqp_solve)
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
    for name, x in samples.items():
        if x:
            per_tick = len(x) / n
            calls = f"  ({per_tick:.0f} calls per tick)" if per_tick > 1.5 else ""
            print(f"{np.median(x[skip:]) * 1e6:8.1f} us  {name}{calls}")
    print(
        f"command: python bench/tick_breakdown.py --scenario {args.scenario} "
        f"--duration {args.duration:g} --controller {args.controller}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
