"""Closed loop at 1 kHz: controller tick (QP included) and MuJoCo step for talos-stand.

Prints the controller tick's p50, p99 and max over all ticks (10 simulated seconds = 10,000
ticks by default), the median MuJoCo step and the real-time factor of the whole loop
(simulated time / wall time, without logging), the QP failures and whether the compiled
kernel (mptc.kernel) ran.

The bench runs without ``OPENBLAS_CORETYPE`` / ``OPENBLAS_L2_SIZE`` (set on this machine
only; ``--keep-env`` keeps them) and prints the BLAS thread pools it sees. ``--load`` runs
the loop twice: idle, then beside a second mptc process ticking the Talos QP controller in an
endless loop (``_timing.Load``).

``--kernel-ab`` switches the compiled kernel on and off on alternate ticks of the same run
and prints the median tick of each: the fair comparison on a machine whose speed drifts
between runs (the real-time factor is then that of the mix).

``--repeat N`` runs it N times in one process and prints each run and the best and median
run (the machine's speed drifts between runs, never in our favour).

    python bench/bench_closed_loop.py [--duration 10] [--scenario talos-walk] [--kernel-ab]
                                      [--repeat 5] [--load]
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
from _timing import LATENCY_HEADER, fmt_latency, header, idle_and_loaded, reexec_clean, summary

from mptc import kernel
from mptc.scenarios import loader


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument(
        "--duration", type=float, default=10.0, help="simulated seconds (10 = 10,000 ticks)"
    )
    ap.add_argument("--scenario", default="talos-stand")
    ap.add_argument("--controller", default="mptc")
    ap.add_argument(
        "--kernel-ab",
        action="store_true",
        help="alternate the compiled kernel on/off tick by tick; print both medians",
    )
    ap.add_argument(
        "--repeat", type=int, default=1, help="runs in this process (prints each, and the best)"
    )
    ap.add_argument("--load", action="store_true", help="idle, then beside a second process")
    ap.add_argument("--keep-env", action="store_true", help="keep OPENBLAS_CORETYPE/_L2_SIZE")
    args = ap.parse_args()
    reexec_clean(args.keep_env)
    if args.repeat < 1:
        ap.error("--repeat must be >= 1")
    if args.kernel_ab and not kernel.available():
        print("--kernel-ab: the compiled kernel is not built", file=sys.stderr)
        return 2
    header(None)
    for kind, runs in idle_and_loaded(lambda: [_run(args) for _ in range(args.repeat)], args.load):
        _print_runs(args, kind, runs)
    if not args.kernel_ab:
        print(f"compiled kernel: {'in use' if kernel.in_use() else 'off (numpy path)'}")
    print(
        f"command: python bench/bench_closed_loop.py --duration {args.duration:g}"
        f" --scenario {args.scenario} --controller {args.controller}"
        + (" --kernel-ab" if args.kernel_ab else "")
        + (f" --repeat {args.repeat}" if args.repeat > 1 else "")
        + (" --load" if args.load else "")
    )
    return 0


def _print_runs(args: argparse.Namespace, kind: str, runs: list[dict]) -> None:
    r = runs[0]
    print(
        f"[{kind}] {args.scenario} ({args.controller}), {r['n']} ticks at 1000 Hz, nv = {r['nv']}"
    )
    for i, r in enumerate(runs):
        tag = f"run {i + 1}/{len(runs)}: " if len(runs) > 1 else ""
        lat = r["latency"]
        print(f"{tag}controller tick: {LATENCY_HEADER} {'mean':>8s} [us]")
        print(f"{tag}                 {fmt_latency(lat)} {lat['mean']:8.1f}")
        if args.kernel_ab:
            print(f"  kernel on:     median {r['on']:.0f} us (even ticks)")
            print(f"  kernel off:    median {r['off']:.0f} us (odd ticks, numpy path)")
        print(f"{tag}MuJoCo step:     median {r['step']:.0f} us")
        print(f"{tag}closed loop:     {r['rt']:.2f}x real time (without logging)")
        # a timing is only worth something when the controller did its job
        print(f"{tag}QP failures:     {r['failures']}; lowest base height {r['min_height']:.3f} m")
    if len(runs) > 1:
        # the machine's speed drifts between runs (never in our favour): the best run is
        # the closest to what the code costs, the median run to what a user sees
        ticks, rts = sorted(r["tick"] for r in runs), sorted(r["rt"] for r in runs)
        print(
            f"over {len(runs)} runs: tick median best {ticks[0]:.0f} us, median "
            f"{float(np.median(ticks)):.0f} us; real time best {rts[-1]:.2f}x, median "
            f"{float(np.median(rts)):.2f}x"
        )


def _run(args: argparse.Namespace) -> dict:
    """One closed-loop run from the scenario's initial state: per-tick times and outcome."""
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
    if args.kernel_ab:
        kernel.use_kernel(True)
    return {
        "n": n,
        "nv": built.model.nv,
        "tick": float(np.median(tick)),
        "p90": float(np.percentile(tick, 90)),
        "latency": summary([tick]),
        "on": float(np.median(tick[0::2])),
        "off": float(np.median(tick[1::2])),
        "step": float(np.median(step)),
        "rt": args.duration / wall,
        "failures": failures,
        "min_height": min_height,
    }


if __name__ == "__main__":
    sys.exit(main())
