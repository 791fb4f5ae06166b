"""The compiled dynamics pass (mptc._dynamics) against today's Pinocchio Python calls, per tick.

Talos (nq 39, nv 38) with the frames a balance stack asks for: left_sole_link,
right_sole_link and torso_2_link world-aligned (placement, J, Jdot), the two soles LOCAL
(contact generators), centroidal terms on. Three ways of getting the same numbers, timed
call by call and alternating in one process (so machine load hits all alike):

* ``compiled``  -- ``Dynamics.update(q, v)``: one call, fresh arrays;
* ``mptc``      -- today's path: ``RobotModel.update`` (check_state, computeMinverse,
  computeGeneralizedGravity, computeCoriolisMatrix), ``RobotModel.frame`` x3,
  ``SurfaceContact.generator`` x2, ``mptc.model.centroidal``;
* ``pin calls`` -- the bare Pinocchio Python calls of that path (no mptc bookkeeping).

Prints p50 / p99 / max [us] over ``--calls`` calls of each (default 10,000) and the ratios.

    PYTHONPATH=src python bench/bench_dynamics.py [--calls 10000]
"""

from __future__ import annotations

import argparse
import gc
import sys
import time

import numpy as np
import pinocchio as pin
from _timing import calibration_ms

from mptc import dynamics, robots
from mptc.contacts import SurfaceContact
from mptc.model import centroidal

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
LOCAL = pin.ReferenceFrame.LOCAL


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=10_000)
    args = ap.parse_args()
    if not dynamics.available():
        print(f"mptc._dynamics not usable: {dynamics.status()}")
        return 1
    robot = robots.load("talos")
    model = robot.model
    lwa = [robot.frame_id(n) for n in ("left_sole_link", "right_sole_link", "torso_2_link")]
    local = lwa[:2]
    contacts = [SurfaceContact(robot, n, 0.2, 0.1) for n in ("left_sole_link", "right_sole_link")]
    dyn = dynamics.for_robot(robot, lwa, local, centroidal=True)
    data, cdata = model.createData(), model.createData()

    rng = np.random.default_rng(0)
    states = [
        (
            np.asarray(pin.integrate(model, robot.q_reference, 0.3 * rng.standard_normal(38))),
            rng.standard_normal(38),
        )
        for _ in range(64)
    ]

    def compiled(q, v):
        return dyn.update(q, v)

    def mptc_path(q, v):
        robot.update(q, v)
        fr = [robot.frame(f) for f in lwa]
        gens = [c.generator(robot) for c in contacts]
        return fr, gens, centroidal(robot)

    def pin_calls(q, v):
        Minv = pin.computeMinverse(model, data, q)
        g = pin.computeGeneralizedGravity(model, data, q)
        C = pin.computeCoriolisMatrix(model, data, q, v)
        fr = [
            (
                pin.updateFramePlacement(model, data, f).copy(),
                pin.getFrameJacobian(model, data, f, LWA),
                pin.getFrameJacobianTimeVariation(model, data, f, LWA),
            )
            for f in lwa
        ]
        gens = [pin.getFrameJacobian(model, data, f, LOCAL) for f in local]
        pin.computeCentroidalMapTimeVariation(model, cdata, q, v)
        cen = (cdata.com[0].copy(), cdata.Ag.copy(), cdata.dAg.copy(), pin.computeTotalMass(model))
        return Minv, g, C, fr, gens, cen

    fns = {"compiled": compiled, "mptc": mptc_path, "pin calls": pin_calls}
    times = {k: np.empty(args.calls) for k in fns}
    for _ in range(200):  # warm-up
        for fn in fns.values():
            fn(*states[0])
    clock = time.perf_counter_ns
    gc_was = gc.isenabled()
    gc.disable()
    try:
        for i in range(args.calls):
            q, v = states[i % len(states)]
            for name, fn in fns.items():
                t0 = clock()
                fn(q, v)
                times[name][i] = (clock() - t0) * 1e-3
    finally:
        if gc_was:
            gc.enable()

    print(
        f"Talos nv {robot.nv}, {len(lwa)} LWA frames, {len(local)} LOCAL, centroidal on; "
        f"{args.calls} calls each, alternating; calibration {calibration_ms():.2f} ms"
    )
    print(f"{'':>10} {'p50':>8} {'p99':>8} {'max':>8}  [us]")
    stats = {}
    for name, t in times.items():
        p50, p99, mx = np.percentile(t, 50), np.percentile(t, 99), t.max()
        stats[name] = (p50, p99)
        print(f"{name:>10} {p50:8.1f} {p99:8.1f} {mx:8.1f}")
    c50, c99 = stats["compiled"]
    for name in ("mptc", "pin calls"):
        p50, p99 = stats[name]
        print(f"{name} / compiled: p50 {p50 / c50:.2f}x, p99 {p99 / c99:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
