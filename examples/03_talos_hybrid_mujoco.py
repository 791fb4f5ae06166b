"""A hybrid ID / MPTC stack on floating-base Talos standing in MuJoCo.

Shows: CoM, angular momentum and torso orientation with the Inverse Dynamics law (IDLaw),
the posture split into legs / upper body, two 6-D sole CartesianTasks with the passive
MPTCLaw, SurfaceContact for both soles, the QP of eq. (50) (QPController) and
MujocoSimulator(robot, dt=1e-3). Gains follow src/mptc/scenarios/talos-stand.yaml: the
light upper-body joints (grippers, (M^-1)_jj ~ 900 1/(kg m^2)) get small damping (0.5) so the
1 kHz sampled loop stays stable; the feet have rotational damping 30 (10x smaller than the
translational 300).

Run:  python examples/03_talos_hybrid_mujoco.py [--duration 2.0]
"""

from __future__ import annotations

import argparse
from fnmatch import fnmatch

import numpy as np

from mptc import CartesianTask, IDLaw, JointTask, MPTCLaw, TaskStack, robots
from mptc.contacts import SurfaceContact
from mptc.controller import QPController
from mptc.sim.mujoco_sim import MujocoSimulator
from mptc.tasks import AngularMomentumTask, CoMTask

FALL_HEIGHT = 0.6  # [m] base below this = fallen (as in the scenarios)


def build(model):
    def joints(*patterns):
        return [j for j in model.joint_names if any(fnmatch(j, p) for p in patterns)]

    foot_K, foot_D = [3000] * 3 + [300] * 3, [300] * 3 + [30] * 3
    stack = TaskStack(model, weighting="pwow")
    stack.add(CoMTask(model), IDLaw(K=3000, D=1000), weight=10.0)
    stack.add(AngularMomentumTask(model), IDLaw(1, 5, kp=1, kd=5), weight=0.1)
    stack.add(
        CartesianTask(model, "torso_2_link", axes=["rx", "ry", "rz"], name="torso"),
        IDLaw(K=300, D=40),
        weight=1.0,
    )
    stack.add(
        JointTask(model, joints("leg_*"), name="posture_legs"), MPTCLaw(K=50, D=5), weight=0.1
    )
    upper = joints("torso_*", "arm_*", "gripper_*", "head_*")
    stack.add(JointTask(model, upper, name="posture_upper"), MPTCLaw(K=30, D=0.5), weight=0.1)
    for side in ("left", "right"):
        stack.add(
            CartesianTask(model, f"{side}_sole_link", name=f"{side}_foot"),
            MPTCLaw(K=foot_K, D=foot_D),
            weight=100.0,
        )
    contacts = [
        SurfaceContact(
            model, f"{s}_sole_link", length=0.18, width=0.11, mu=0.7, f_min=10, name=f"{s}_sole"
        )
        for s in ("left", "right")
    ]
    return QPController(stack, contacts)


def run(duration: float = 2.0) -> dict:
    model = robots.load("talos")
    ctrl = build(model)
    sim = MujocoSimulator(robots.load("talos"), dt=1e-3)
    sim.reset(model.q_reference, np.zeros(model.nv))
    weight = model.mass * 9.81
    min_height, ratios, qp_fail, steps = np.inf, [], 0, 0
    for _ in range(int(round(duration / sim.dt))):
        q, v = sim.state()
        min_height = min(min_height, float(q[2]))
        if q[2] < FALL_HEIGHT:
            break
        res = ctrl.compute(q, v, t=sim.time)
        qp_fail += res.status != "ok"
        sim.step(res.tau_j)
        steps += 1
        fz = sum(w[2] for w in sim.contact_wrenches().values())
        ratios.append(fz / weight)
    q, _ = sim.state()
    return {
        "stayed_up": bool(min_height >= FALL_HEIGHT),
        "base_height_m": float(q[2]),
        "min_base_height_m": min_height,
        "force_over_weight": float(np.mean(ratios[-100:])),
        "qp_failures": int(qp_fail),
        "steps": steps,
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=2.0, help="[s]")
    a = p.parse_args(argv)
    r = run(a.duration)
    print(
        f"stayed up: {r['stayed_up']}  (base height {r['base_height_m']:.3f} m, "
        f"min {r['min_base_height_m']:.3f} m)"
    )
    print(
        f"contact force sum / weight (last 0.1 s): {r['force_over_weight']:.3f}   "
        f"QP failures: {r['qp_failures']}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
