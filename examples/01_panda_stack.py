"""A joint + Cartesian MPTC stack on the Panda, torques computed in your own loop.

Shows: CartesianTask ('panda_hand', x/y/z) with a minimum-jerk reference to a point 10 cm
away + a low-weight posture task, Controller(stack).compute(q, v, t).tau, and the dynamics
integrated by hand (pinocchio.aba, semi-implicit Euler, 1 kHz) -- no mptc simulator.

Run:  python examples/01_panda_stack.py [--duration 2.0] [--dt 0.001]
"""

from __future__ import annotations

import argparse

import numpy as np
import pinocchio as pin

from mptc import CartesianTask, Controller, MPTCLaw, PostureTask, TaskStack, robots
from mptc.references import MinimumJerk


def run(duration: float = 2.0, dt: float = 1e-3) -> dict:
    model = robots.load("panda")
    hand = CartesianTask(model, "panda_hand", axes=["x", "y", "z"])
    p0 = hand.position(0.0)[0]
    goal = p0 + np.array([0.0, 0.10, 0.0])  # 10 cm to the side
    hand.set_reference(MinimumJerk(p0, goal, t_start=0.0, duration=1.0))
    stack = TaskStack(model, weighting="pwow")
    stack.add(hand, MPTCLaw(K=800, D=80))
    stack.add(PostureTask(model), MPTCLaw(K=20, D=4), weight=0.1)
    ctrl = Controller(stack)

    pm, data = model.model, model.model.createData()
    q, v = model.q_reference.copy(), np.zeros(model.nv)
    for i in range(int(round(duration / dt))):
        res = ctrl.compute(q, v, t=i * dt)
        a = pin.aba(pm, data, q, v, res.tau)  # your own plant
        v = v + dt * a  # semi-implicit Euler
        q = pin.integrate(pm, q, dt * v)
    pin.framesForwardKinematics(pm, data, q)
    err = float(np.linalg.norm(goal - data.oMf[hand.frame_id].translation))
    return {"hand_error_m": err, "V": float(res.lyapunov.V), "steps": i + 1}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=2.0, help="[s]")
    p.add_argument("--dt", type=float, default=1e-3, help="control/integration period [s]")
    a = p.parse_args(argv)
    r = run(a.duration, a.dt)
    print(f"final hand error: {r['hand_error_m'] * 1e3:.3f} mm   V: {r['V']:.3e} J")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
