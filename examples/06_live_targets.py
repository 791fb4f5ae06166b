"""Drive a Panda's hand along targets produced outside mptc, in closed loop.

Shows the live-target API: ``CartesianTask.set_target(position=..., twist=...)`` called from
your own loop between ticks, and ``RobotModel.state_from(names, positions, velocities)``
turning a joint-state message (names, positions, velocities, as a robot driver or a ROS
``JointState`` gives them) into q, v. An "external" generator (standing for another program)
streams points of a 5 cm circle; mptc's Pinocchio simulator closes the loop at 1 kHz.

Run:  python examples/06_live_targets.py [--duration 3]
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Iterator

import numpy as np

from mptc import CartesianTask, Controller, MPTCLaw, PostureTask, TaskStack, robots
from mptc.sim.pinocchio_sim import PinocchioSimulator


def circle(center: np.ndarray, radius: float, period: float, dt: float) -> Iterator[tuple]:
    """Another program's stream of targets: (position [m], velocity [m/s]) every dt."""
    w, t = 2 * math.pi / period, 0.0
    while True:
        c, s = math.cos(w * t), math.sin(w * t)
        yield center + radius * np.array([0.0, c, s]), radius * w * np.array([0.0, -s, c])
        t += dt


def run(duration: float = 3.0) -> dict:
    panda = robots.load("panda")
    hand = CartesianTask(panda, "panda_hand", axes=["x", "y", "z"], name="hand")
    stack = TaskStack(panda)
    stack.add(hand, MPTCLaw(K=1500, D=80))
    stack.add(PostureTask(panda), MPTCLaw(K=10, D=2), weight=0.05)
    ctrl = Controller(stack)
    sim = PinocchioSimulator(robots.load("panda"), dt=1e-3, integrator="semi_implicit_euler")
    sim.reset(panda.q_reference, np.zeros(panda.nv))
    panda.update(panda.q_reference, np.zeros(panda.nv))
    start = panda.frame(hand.frame_id).placement.translation.copy()
    targets = circle(start - np.array([0.0, 0.05, 0.0]), 0.05, 2.0, sim.dt)
    errors = []
    for _ in range(int(round(duration / sim.dt))):
        q, v = sim.state()
        # the robot's driver reports joint names, positions and velocities
        msg = {"name": panda.joint_names, "position": panda.joint_positions(q), "velocity": v}
        q_meas, v_meas = panda.state_from(msg["name"], msg["position"], msg["velocity"])
        p, pd = next(targets)
        hand.set_target(position=p, twist=np.concatenate((pd, np.zeros(3))))
        res = ctrl.compute(q_meas, v_meas, sim.time)
        sim.step(res.tau_j)
        errors.append(float(np.linalg.norm(res.stacked_terms.x_err[:3])))
    return {"max_error_m": max(errors), "final_second_max_error_m": max(errors[-1000:])}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=3.0, help="simulated seconds [s]")
    r = run(ap.parse_args(argv).duration)
    print(f"hand tracking error: max {1e3 * r['max_error_m']:.2f} mm, "
          f"last second {1e3 * r['final_second_max_error_m']:.2f} mm")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
