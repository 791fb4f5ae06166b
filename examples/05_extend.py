"""Extend mptc: a task kind, a law and a contact type of your own (docs/architecture.md).

Shows the three recipes of docs/architecture.md, each one class, with nothing else edited:

* ``FrameHeightTask`` -- a task: the height z [m] of a frame (one row of its Jacobian);
* ``DampingLaw`` -- a law: f_des = T tau_g + M_k Q_k v + (C_k + D_k) xd_err, eq. (17)
  without stiffness: gravity and Coriolis compensated, pure damping (vectorised over all
  tasks that use it);
* ``OctagonalPointContact`` -- a contact type: a point contact whose friction cone is an
  8-sided pyramid (tighter than the built-in 4-sided one).

The first two drive a Panda in closed loop with mptc's own Pinocchio simulator (the hand
rises 5 cm while the posture is only damped); the contact type carries Talos's weight in
one QP tick of eq. (50).

Run:  python examples/05_extend.py [--duration 1.5]
"""

from __future__ import annotations

import argparse

import numpy as np

from mptc import Controller, MPTCLaw, PostureTask, QPController, TaskStack, robots
from mptc.contacts import Contact
from mptc.laws import Law, LawRows
from mptc.model import RobotModel
from mptc.references import Constant
from mptc.sim.pinocchio_sim import PinocchioSimulator
from mptc.tasks import CartesianTask, CoMTask
from mptc.tasks.base import RowBuffers, Task


class FrameHeightTask(Task):
    """x_k = z of a frame's origin [m] (world); J_k is the z row of its Jacobian."""

    def __init__(self, model: RobotModel, frame: str, height: float, name: str = "height"):
        self.name, self.dim = name, 1
        self.frame_id = model.frame_id(frame)  # an unknown frame lists the valid ones
        self.reference = Constant(np.array([height]))

    def write_rows(self, model: RobotModel, t: float, out: RowBuffers) -> None:
        ft = model.frame(self.frame_id)
        z_ref, zd_ref, zdd_ref = self.reference(t)
        out.add(z_ref - ft.placement.translation[2:], zd_ref, zdd_ref, ft.J[2:3], ft.Jdot[2:3])


class DampingLaw(Law):
    """Eq. (17) without stiffness and reference acceleration: K is only the monitor's."""

    kind = "damping"

    @classmethod
    def desired_forces(cls, rows: LawRows) -> np.ndarray:
        f = rows.gain("D").dot(rows.xd_err)
        f += rows.T_tau_g
        f += rows.Mk.dot(rows.Qv + rows.coriolis_accel)  # M_k Q_k v + C_k xd_err
        return f


class OctagonalPointContact(Contact):
    """A point contact, |f_t . n_i| <= mu cos(pi/8) f_z over 8 directions n_i (a pyramid
    inscribed in the friction cone), f_z within the activation's bounds (rows 0, 1)."""

    dim = 3

    def constraint_matrix(self) -> np.ndarray:
        m = self.mu * np.cos(np.pi / 8)
        rows = [[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]]
        for a in np.arange(8) * np.pi / 4:
            rows.append([np.cos(a), np.sin(a), -m])
        return np.array(rows)


def run(duration: float = 1.5) -> dict:
    # a task and a law of one's own, in closed loop with the Pinocchio simulator
    panda = robots.load("panda")
    q0 = panda.q_reference.copy()
    panda.update(q0, np.zeros(panda.nv))
    z0 = float(panda.frame(panda.frame_id("panda_hand")).placement.translation[2])
    stack = TaskStack(panda)
    stack.add(FrameHeightTask(panda, "panda_hand", z0 + 0.05), MPTCLaw(K=400, D=40))
    stack.add(PostureTask(panda), DampingLaw(K=1.0, D=2.0), weight=0.1)
    ctrl = Controller(stack)
    sim = PinocchioSimulator(robots.load("panda"), dt=1e-3, integrator="semi_implicit_euler")
    sim.reset(q0, np.zeros(panda.nv))
    V = []
    for _ in range(int(round(duration / sim.dt))):
        q, v = sim.state()
        res = ctrl.compute(q, v, sim.time)
        V.append(res.lyapunov.V)
        sim.step(res.tau_j)
    q, v = sim.state()
    panda.update(q, v)
    z = float(panda.frame(panda.frame_id("panda_hand")).placement.translation[2])
    # a contact type of one's own, in one QP tick on Talos standing on two points
    talos = robots.load("talos")
    contacts = [
        OctagonalPointContact(talos, f"{s}_sole_link", mu=0.7, name=f"{s}_point")
        for s in ("left", "right")
    ]
    tstack = TaskStack(talos)
    tstack.add(CoMTask(talos), MPTCLaw(K=1000, D=200), weight=10.0)
    tstack.add(PostureTask(talos), MPTCLaw(K=50, D=5), weight=0.1)
    for s in ("left", "right"):
        tstack.add(CartesianTask(talos, f"{s}_sole_link", axes=["x", "y", "z"]), MPTCLaw(3000, 300))
    tres = QPController(tstack, contacts).compute(talos.q_reference, np.zeros(talos.nv))
    w = np.array(tres.wrenches)
    return {
        "hand_height_error_m": abs(z - (z0 + 0.05)),
        "V_start": V[0],
        "V_end": V[-1],
        "qp_status": tres.status,
        "contact_force_over_weight": float(w[:, 2].sum() / (talos.mass * 9.81)),
        "max_friction_use": float(
            (np.linalg.norm(w[:, :2], axis=1) / np.maximum(w[:, 2], 1e-9)).max()
        ),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=1.5, help="simulated seconds [s]")
    r = run(ap.parse_args(argv).duration)
    print(f"hand height error: {1e3 * r['hand_height_error_m']:.2f} mm")
    print(f"V: {r['V_start']:.3f} J -> {r['V_end']:.5f} J")
    print(
        f"octagonal point contacts: QP {r['qp_status']}, "
        f"normal force / weight {r['contact_force_over_weight']:.3f}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
