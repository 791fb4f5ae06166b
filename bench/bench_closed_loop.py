"""Closed loop at 1 kHz: controller tick (QP included) and MuJoCo step for talos-stand.

Prints the median controller tick, the median MuJoCo step and the real-time factor of the
whole loop (simulated time / wall time, logging included).

    python bench/bench_closed_loop.py [--duration 5]
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from mptc.scenarios import loader


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--duration", type=float, default=5.0, help="simulated seconds")
    ap.add_argument("--scenario", default="talos-stand")
    ap.add_argument("--controller", default="mptc")
    args = ap.parse_args()
    sc, f = loader.load(args.scenario, [f"duration={args.duration}"])
    built = loader.build(sc, f, args.controller)
    ctrl, sim = built.controller, built.simulator
    sim.reset(built.q0, built.v0)
    n = int(round(args.duration / sim.dt))
    tick, step = np.empty(n), np.empty(n)
    wall0 = time.perf_counter()
    for i in range(n):
        q, v = sim.state()
        t0 = time.perf_counter()
        res = ctrl.compute(q, v, i * sim.dt)
        t1 = time.perf_counter()
        sim.step(res.tau_j)
        t2 = time.perf_counter()
        tick[i], step[i] = (t1 - t0) * 1e6, (t2 - t1) * 1e6
    wall = time.perf_counter() - wall0
    print(
        f"{args.scenario} ({args.controller}), {n} ticks at {1 / sim.dt:.0f} Hz, nv = {built.model.nv}"
    )
    print(f"controller tick: median {np.median(tick):.0f} us, p90 {np.percentile(tick, 90):.0f} us")
    print(f"MuJoCo step:     median {np.median(step):.0f} us")
    print(f"closed loop:     {args.duration / wall:.2f}x real time (without logging)")
    print(
        f"command: python bench/bench_closed_loop.py --duration {args.duration:g}"
        f" --scenario {args.scenario} --controller {args.controller}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
