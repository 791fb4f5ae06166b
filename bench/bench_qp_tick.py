"""Benchmark of one floating-base QP control tick, ``QPController.compute(q, v, t)``.

Setup (as ``tests/test_qp.py::_talos_stack`` and ``_contacts``): Talos (``robots.load("talos")``,
nv = 38, 32 actuated joints), PWOW weighting, 53 task rows:

* CoMTask (MPTC, K=3000, D=1000, psi=10), AngularMomentumTask (ID, kp=1, kd=5, psi=0.1),
* torso orientation (CartesianTask rx, ry, rz on ``torso_2_link``, MPTC K=300, D=40),
* PostureTask over all joints (MPTC K=50, D=5, psi=0.1),
* two 6-D foot tasks on ``left_sole_link`` / ``right_sole_link`` (MPTC, psi=100),

and two SurfaceContacts (0.18 x 0.11 m soles): u = [tau_j; w_l; w_r] has 44 variables,
24 contact inequality rows plus the torque bounds. Backend: ``--backend`` (default daqp).

Each tick is timed on its own with ``time.perf_counter`` at 50 fixed-seed perturbed states
(q = integrate(q_reference, 0.05 N(0,1)), v = 0.5 N(0,1), as in tests/test_qp.py; at these
states ~9 torque limits and ~7 contact rows are active, so daqp needs ~30 iterations;
``--q-scale`` / ``--v-scale`` change the perturbation) visited in turn, t advancing by 1 ms,
after a warm-up. Reported: p50, p99 and max [us] over all timed ticks (10,000 by default),
the mean, and the best of the per-round medians (this 2-core machine's speed drifts by tens of
percent over minutes).

The bench runs without ``OPENBLAS_CORETYPE`` / ``OPENBLAS_L2_SIZE`` (set on this machine
only; ``--keep-env`` keeps them) and prints the BLAS thread pools it sees. ``--load`` measures
twice: idle, then beside a second mptc process ticking the same controller in an endless loop
(``_timing.Load``).

    python bench/bench_qp_tick.py                       # N=2000 ticks x 5 rounds
    python bench/bench_qp_tick.py --load                # idle, then beside a second process
    python bench/bench_qp_tick.py --n 5000 --rounds 5 --backend proxqp
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _timing import (
    LATENCY_HEADER,
    blas_limit,
    fmt_latency,
    header,
    idle_and_loaded,
    reexec_clean,
    summary,
)

SOLE = (0.18, 0.11)


def build(backend: str = "daqp", rigid: bool = False):
    from mptc import CartesianTask, IDLaw, MPTCLaw, PostureTask, TaskStack, robots
    from mptc.contacts import SurfaceContact
    from mptc.controller import QPController
    from mptc.tasks import AngularMomentumTask, CoMTask

    model = robots.load("talos")
    s = TaskStack(model)
    s.add(CoMTask(model), MPTCLaw(3000, 1000), 10.0)
    s.add(AngularMomentumTask(model), IDLaw(1, 5, kp=1, kd=5), 0.1)
    s.add(
        CartesianTask(model, "torso_2_link", axes=["rx", "ry", "rz"], name="torso"),
        MPTCLaw(300, 40),
    )
    s.add(PostureTask(model), MPTCLaw(50, 5), 0.1)
    for side in ("left", "right"):
        s.add(
            CartesianTask(model, f"{side}_sole_link", name=f"{side}_foot"),
            MPTCLaw([3000] * 3 + [300] * 3, [300] * 3 + [30] * 3),
            100.0,
        )
    contacts = [
        SurfaceContact(model, f"{side}_sole_link", *SOLE, name=f"{side}_sole")
        for side in ("left", "right")
    ]
    return model, QPController(s, contacts, backend=backend, rigid_contacts=rigid)


def states(model, n: int = 50, seed: int = 7, q_scale: float = 0.05, v_scale: float = 0.5):
    import pinocchio as pin

    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        q = pin.integrate(model.model, model.q_reference, q_scale * rng.standard_normal(model.nv))
        out.append((q, v_scale * rng.standard_normal(model.nv)))
    return out


def run_ticks(ctrl, sts: list, n: int) -> tuple[np.ndarray, int]:
    """``n`` ticks over ``sts`` in turn (t advancing by 1 ms): per-tick times [us] and the
    number of ticks with status ok."""
    pc = time.perf_counter
    k = len(sts)
    ts = np.empty(n)
    n_ok = 0
    for i in range(n):
        q, v = sts[i % k]
        t = 1e-3 * i
        t0 = pc()
        r = ctrl.compute(q, v, t)
        ts[i] = pc() - t0
        n_ok += r.status == "ok"
    ts *= 1e6
    return ts, n_ok


def bench(
    n: int,
    rounds: int,
    warmup: int,
    backend: str,
    rigid: bool,
    q_scale: float = 0.05,
    v_scale: float = 0.5,
) -> dict:
    model, ctrl = build(backend, rigid)
    sts = states(model, q_scale=q_scale, v_scale=v_scale)
    run_ticks(ctrl, sts, warmup)
    samples, medians, n_ok = [], [], 0
    for _ in range(rounds):
        ts, ok = run_ticks(ctrl, sts, n)
        n_ok += ok
        samples.append(ts)
        medians.append(float(np.median(ts)))
    return {
        "nv": model.nv,
        "rows": ctrl.stack.dim,
        "n_u": ctrl.qp.n_u,
        **summary(samples, medians),
        "ok": n_ok / sum(x.size for x in samples),
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument(
        "--n", type=int, default=2000, help="timed ticks per round (default 2000, >= 1000)"
    )
    p.add_argument("--rounds", type=int, default=5, help="rounds (default 5)")
    p.add_argument("--warmup", type=int, default=300, help="untimed ticks first (default 300)")
    p.add_argument("--backend", default="daqp", choices=["daqp", "proxqp"])
    p.add_argument("--rigid", action="store_true", help="rigid-contact equality rows too")
    p.add_argument("--q-scale", type=float, default=0.05, help="q perturbation [rad] (0.05)")
    p.add_argument("--v-scale", type=float, default=0.5, help="v perturbation [rad/s] (0.5)")
    p.add_argument("--load", action="store_true", help="idle, then beside a second process")
    p.add_argument("--keep-env", action="store_true", help="keep OPENBLAS_CORETYPE/_L2_SIZE")
    p.add_argument(
        "--blas-threads", type=int, default=None,
        help="limit the BLAS pools to N threads while timing (threadpoolctl; default: not)",
    )  # fmt: skip
    a = p.parse_args(argv)
    if a.n < 1000:
        p.error("--n must be >= 1000")
    reexec_clean(a.keep_env)
    header(argv)

    def run() -> dict:
        with blas_limit(a.blas_threads):
            return bench(a.n, a.rounds, a.warmup, a.backend, a.rigid, a.q_scale, a.v_scale)

    label = f"talos-qp/{a.backend}" + ("/rigid" if a.rigid else "")
    print(
        f"{'setup':18s} {'load':6s} {'nv':>3s} {'rows':>4s} {'n_u':>4s} {LATENCY_HEADER} "
        f"{'mean':>8s} {'best-rnd':>8s}   [us per QPController.compute; {a.rounds} x {a.n} "
        "ticks" + (f"; BLAS limited to {a.blas_threads} thread(s)]" if a.blas_threads else "]")
    )
    for kind, r in idle_and_loaded(run, a.load):
        print(
            f"{label:18s} {kind:6s} {r['nv']:3d} {r['rows']:4d} {r['n_u']:4d} {fmt_latency(r)} "
            f"{r['mean']:8.1f} {r['best_round_median']:8.1f}   (status ok: {100 * r['ok']:.1f} %)",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
