"""Benchmark of one control tick, ``Controller.compute(q, v, t)``.

Two setups (regulation, pseudo-inverse solver, PWOW weighting):

* ``talos_left_leg`` (6 DoF, 12 task rows): JointTask A (first 3 joints, K=300, D=diag(40,20,10)),
  JointTask B (last 3 joints, K=40, D=2), 6-D CartesianTask on ``left_sole_link``
  (K=diag(2000 x3, 100 x3), D=diag(500 x3, 20 x3)).
* ``panda`` (7 DoF, 17 task rows): 6-D CartesianTask on ``panda_hand`` (K=diag(1000 x3, 100 x3),
  D=diag(60 x3, 10 x3)), JointTask on the first 4 joints (K=50, D=5, psi=0.5), PostureTask on
  all joints (K=10, D=1, psi=0.1).

Each tick is timed on its own with ``time.perf_counter`` at 50 random-but-fixed states (seeded;
q = q_reference + 0.3 N(0,1), v ~ N(0,1) rad/s) visited in turn, t advancing by 1 ms, after a
warm-up. Reported: p50, p99 and max [us] over all timed ticks (10,000 per setup by default),
the mean, and the best of the per-round medians (this 2-core machine's speed drifts by tens of
percent over minutes).

The bench runs without ``OPENBLAS_CORETYPE`` / ``OPENBLAS_L2_SIZE`` (set on this machine
only; ``--keep-env`` keeps them) and prints the BLAS thread pools it sees. ``--load`` measures
each setup twice: idle, then beside a second mptc process ticking the Talos QP controller in
an endless loop (``_timing.Load``).

The solver is eq. (36) alone (``PinvSolver(model, torque_limits=False)``): the random states
ask for torques beyond the effort limits on many ticks. ``--limits`` times the default solver
instead (effort limits on: a QP with the same cost on the ticks where eq. 36 exceeds them) and
prints the fraction of ticks solved as a QP.

``--full`` also reads ``result.lyapunov`` and ``result.tasks`` in the timed region (they are
built lazily, on first access, so plain ``compute`` does not pay for them).

    python bench/bench_tick.py                 # N=2000 ticks x 5 rounds per setup
    python bench/bench_tick.py --load          # idle, then beside a second process
    python bench/bench_tick.py --n 5000 --rounds 5 --full
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _timing import LATENCY_HEADER, fmt_latency, header, idle_and_loaded, reexec_clean, summary


def build(name: str, limits: bool = False):
    from mptc import CartesianTask, Controller, JointTask, MPTCLaw, PostureTask, TaskStack, robots
    from mptc.solvers import PinvSolver

    model = robots.load(name)
    joints = model.joint_names
    stack = TaskStack(model, "pwow")
    if name == "talos_left_leg":
        stack.add(JointTask(model, joints[:3], name="A"), MPTCLaw(300, [40, 20, 10]))
        stack.add(JointTask(model, joints[3:], name="B"), MPTCLaw(40, 2))
        stack.add(
            CartesianTask(model, "left_sole_link", name="foot"),
            MPTCLaw([2000] * 3 + [100] * 3, [500] * 3 + [20] * 3),
        )
    elif name == "panda":
        stack.add(
            CartesianTask(model, "panda_hand", name="hand"),
            MPTCLaw([1000] * 3 + [100] * 3, [60] * 3 + [10] * 3),
        )
        stack.add(JointTask(model, joints[:4], name="j4"), MPTCLaw(50, 5), weight=0.5)
        stack.add(PostureTask(model), MPTCLaw(10, 1), weight=0.1)
    else:
        raise SystemExit(f"unknown setup {name!r}")
    return model, Controller(stack, PinvSolver(model, torque_limits=None if limits else False))


def states(model, n: int = 50, seed: int = 7):
    rng = np.random.default_rng(seed)
    return [
        (model.q_reference + 0.3 * rng.standard_normal(model.nq), rng.standard_normal(model.nv))
        for _ in range(n)
    ]


def bench(name: str, n: int, rounds: int, warmup: int, full: bool, limits: bool = False) -> dict:
    model, ctrl = build(name, limits)
    sts = states(model)
    pc = time.perf_counter
    k = len(sts)
    for i in range(warmup):
        q, v = sts[i % k]
        r = ctrl.compute(q, v, 1e-3 * i)
        if full:
            r.lyapunov, r.tasks  # noqa: B018
    samples, medians = [], []
    for _ in range(rounds):
        ts = np.empty(n)
        for i in range(n):
            q, v = sts[i % k]
            t = 1e-3 * i
            if full:
                t0 = pc()
                r = ctrl.compute(q, v, t)
                r.lyapunov, r.tasks  # noqa: B018
                ts[i] = pc() - t0
            else:
                t0 = pc()
                ctrl.compute(q, v, t)
                ts[i] = pc() - t0
        ts *= 1e6
        samples.append(ts)
        medians.append(float(np.median(ts)))
    return {
        "setup": name,
        "nv": model.nv,
        "rows": sum(e.task.dim for e in ctrl.stack.entries),
        "qp_fraction": ctrl.solver.limited_ticks / (warmup + n * rounds),
        **summary(samples, medians),
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--n", type=int, default=2000, help="timed ticks per round (default 2000)")
    p.add_argument("--rounds", type=int, default=5, help="rounds per setup (default 5)")
    p.add_argument("--warmup", type=int, default=500, help="untimed ticks first (default 500)")
    p.add_argument(
        "--full",
        action="store_true",
        help="also build result.lyapunov and result.tasks inside the timed region",
    )
    p.add_argument(
        "--limits", action="store_true", help="the default solver, within the effort limits"
    )
    p.add_argument("--setups", nargs="+", default=["talos_left_leg", "panda"])
    p.add_argument("--load", action="store_true", help="idle, then beside a second process")
    p.add_argument("--keep-env", action="store_true", help="keep OPENBLAS_CORETYPE/_L2_SIZE")
    a = p.parse_args(argv)
    reexec_clean(a.keep_env)
    header(argv)
    what = "compute + lyapunov + tasks" if a.full else "compute"
    print(
        f"{'setup':16s} {'load':6s} {'nv':>3s} {'rows':>4s} {LATENCY_HEADER} {'mean':>8s} "
        f"{'best-rnd':>8s}   [us per tick: {what}; {a.rounds} x {a.n} ticks]"
    )
    for name in a.setups:

        def run(name: str = name) -> dict:
            return bench(name, a.n, a.rounds, a.warmup, a.full, a.limits)

        for kind, r in idle_and_loaded(run, a.load):
            print(
                f"{r['setup']:16s} {kind:6s} {r['nv']:3d} {r['rows']:4d} {fmt_latency(r)} "
                f"{r['mean']:8.1f} {r['best_round_median']:8.1f}"
                + (f"   QP on {100 * r['qp_fraction']:.0f} % of ticks" if a.limits else ""),
                flush=True,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
