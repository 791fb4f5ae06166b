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
after a warm-up. Reported: median, p90 and mean [us] over all timed ticks, and the best
of the per-round medians (this 2-core machine's speed drifts by tens of percent over minutes).

    python bench/bench_qp_tick.py                       # N=2000 ticks x 3 rounds
    python bench/bench_qp_tick.py --n 5000 --rounds 5 --backend proxqp
"""

from __future__ import annotations

import argparse
import platform
import sys
import time

import numpy as np
from _timing import calibration_ms, summary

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
    pc = time.perf_counter
    k = len(sts)
    for i in range(warmup):
        q, v = sts[i % k]
        ctrl.compute(q, v, 1e-3 * i)
    samples, medians, n_ok = [], [], 0
    for _ in range(rounds):
        ts = np.empty(n)
        for i in range(n):
            q, v = sts[i % k]
            t = 1e-3 * i
            t0 = pc()
            r = ctrl.compute(q, v, t)
            ts[i] = pc() - t0
            n_ok += r.status == "ok"
        ts *= 1e6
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
    p.add_argument("--rounds", type=int, default=3, help="rounds (default 3)")
    p.add_argument("--warmup", type=int, default=300, help="untimed ticks first (default 300)")
    p.add_argument("--backend", default="daqp", choices=["daqp", "proxqp"])
    p.add_argument("--rigid", action="store_true", help="rigid-contact equality rows too")
    p.add_argument("--q-scale", type=float, default=0.05, help="q perturbation [rad] (0.05)")
    p.add_argument("--v-scale", type=float, default=0.5, help="v perturbation [rad/s] (0.5)")
    a = p.parse_args(argv)
    if a.n < 1000:
        p.error("--n must be >= 1000")
    import mptc

    args = argv if argv is not None else sys.argv[1:]
    print("command: python " + " ".join([sys.argv[0], *args]))
    print(f"mptc {mptc.__file__}  python {platform.python_version()}  numpy {np.__version__}")
    print(f"calibration loop: {calibration_ms():.2f} ms (smaller = faster machine right now)")
    r = bench(a.n, a.rounds, a.warmup, a.backend, a.rigid, a.q_scale, a.v_scale)
    label = f"talos-qp/{a.backend}" + ("/rigid" if a.rigid else "")
    print(
        f"{'setup':18s} {'nv':>3s} {'rows':>4s} {'n_u':>4s} {'median':>8s} {'p90':>8s} "
        f"{'mean':>8s} {'best-round':>10s}   [us per QPController.compute; "
        f"{a.rounds} x {a.n} ticks]"
    )
    print(
        f"{label:18s} {r['nv']:3d} {r['rows']:4d} {r['n_u']:4d} {r['median']:8.1f} "
        f"{r['p90']:8.1f} {r['mean']:8.1f} {r['best_round_median']:10.1f}   "
        f"(status ok: {100 * r['ok']:.1f} %)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
