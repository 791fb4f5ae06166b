"""Closed loop at 1 kHz: controller tick (QP included) and MuJoCo step for talos-stand.

Prints the median controller tick, the median MuJoCo step and the real-time factor of the
whole loop (simulated time / wall time, without logging), the QP failures and whether the
compiled kernel (mptc.kernel) ran.

``--kernel-ab`` switches the compiled kernel on and off on alternate ticks of the same run
and prints the median tick of each: the fair comparison on a machine whose speed drifts
between runs (the real-time factor is then that of the mix).

    python bench/bench_closed_loop.py [--duration 5] [--scenario talos-walk] [--kernel-ab]
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from mptc import kernel
from mptc.scenarios import loader


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--duration", type=float, default=5.0, help="simulated seconds")
    ap.add_argument("--scenario", default="talos-stand")
    ap.add_argument("--controller", default="mptc")
    ap.add_argument(
        "--kernel-ab",
        action="store_true",
        help="alternate the compiled kernel on/off tick by tick; print both medians",
    )
    args = ap.parse_args()
    if args.kernel_ab and not kernel.available():
        print("--kernel-ab: the compiled kernel is not built", file=sys.stderr)
        return 2
    sc, f = loader.load(args.scenario, [f"duration={args.duration}"])
    built = loader.build(sc, f, args.controller)
    ctrl, sim = built.controller, built.simulator
    sim.reset(built.q0, built.v0)
    n = int(round(args.duration / sim.dt))
    tick, step = np.empty(n), np.empty(n)
    failures, min_height = 0, np.inf
    wall0 = time.perf_counter()
    for i in range(n):
        q, v = sim.state()
        min_height = min(min_height, float(q[2]))
        if args.kernel_ab:
            kernel.use_kernel(i % 2 == 0)
        t0 = time.perf_counter()
        res = ctrl.compute(q, v, i * sim.dt)
        t1 = time.perf_counter()
        failures += res.status != "ok"
        sim.step(res.tau_j)
        t2 = time.perf_counter()
        tick[i], step[i] = (t1 - t0) * 1e6, (t2 - t1) * 1e6
    wall = time.perf_counter() - wall0
    print(
        f"{args.scenario} ({args.controller}), {n} ticks at {1 / sim.dt:.0f} Hz, nv = {built.model.nv}"
    )
    print(f"controller tick: median {np.median(tick):.0f} us, p90 {np.percentile(tick, 90):.0f} us")
    if args.kernel_ab:
        on, off = np.median(tick[0::2]), np.median(tick[1::2])
        print(f"  kernel on:     median {on:.0f} us (even ticks)")
        print(f"  kernel off:    median {off:.0f} us (odd ticks, numpy path)")
    print(f"MuJoCo step:     median {np.median(step):.0f} us")
    print(f"closed loop:     {args.duration / wall:.2f}x real time (without logging)")
    # a timing is only worth something when the controller did its job
    print(f"QP failures:     {failures}; lowest base height {min_height:.3f} m")
    if not args.kernel_ab:
        print(f"compiled kernel: {'in use' if kernel.in_use() else 'off (numpy path)'}")
    print(
        f"command: python bench/bench_closed_loop.py --duration {args.duration:g}"
        f" --scenario {args.scenario} --controller {args.controller}"
        + (" --kernel-ab" if args.kernel_ab else "")
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
