"""Starter scenario files written by ``mptc new NAME --robot R``."""

from __future__ import annotations

import numpy as np

from mptc.model import RobotModel
from mptc.starter_design import StarterDesign, design_starter

_FIXED = """# {name}: a starter scenario for {robot} (written by `mptc new`). Edit and run with
#   mptc check {name}.yaml     (validate without running; warns about unstable gains)
#   mptc run {name}.yaml       (simulate; writes metrics.json, log.npz and plots)
# Every key is described in docs/scenarios.md. Units: rad, m, s, N, Nm.
# The gains fit this robot: damping_ratio 1 (critically damped with the task inertia at the
# initial state), stiffness such that each task's fastest mode uses {fmin:g} to {fraction:g} of
# the {integrator} stability limit at dt = {dt:g} s ({note}).
name: {name}
description: >
  {robot}: a Cartesian position task on {frame} and a posture task, MPTC laws, PWOW weighting.
robot: {robot}
duration: 3.0                 # [s]
weighting: pwow               # pwow (eq. 41) | identity | acceleration
initial_state:
  q: reference                # the robot's reference posture{offset_comment}{offset}
simulator:
  type: pinocchio             # forward dynamics of eq. (3)
  dt: {dt:g}                   # [s]
  integrator: {integrator}             # controller evaluated at every stage
tasks:
  - name: tip
    type: cartesian
    frame: {frame}
    axes: {axes}           # any of x, y, z, rx, ry, rz
    K: {K_tip:.4g}                    # stiffness [N/m]
    damping_ratio: 1.0        # D from K and the task inertia (or give D [Ns/m])
    weight: 1.0               # psi_k
    # move {goal_cm:.3g} cm along {axis0} in 1 s (minimum jerk), starting from where the frame is
    position: {{type: min_jerk, start: initial, goal: {goal}, goal_is_offset: true,
               t_start: 0.5, duration: 1.0}}
  - name: posture
    type: joint
    joints: all
    K: {K_posture:.4g}                     # [Nm/rad]
    damping_ratio: 1.0        # (or give D [Nms/rad])
    weight: 0.01              # small: where it conflicts with the tip, the tip wins
    reference: {{type: constant, value: initial}}   # hold the initial posture
events: []
"""

_FLOATING = """# {name}: a starter scenario for the floating-base robot {robot} (written by `mptc new`).
#   mptc check {name}.yaml  /  mptc run {name}.yaml
# A floating base needs contacts and the QP of eq. (50); see talos-stand.yaml for a full
# example. Every key is described in docs/scenarios.md. Units: rad, m, s, N, Nm.
name: {name}
description: >
  {robot} standing in MuJoCo: CoM, posture and the contact feet in one QP.
robot: {robot}
duration: 3.0
weighting: pwow
initial_state: {{q: reference}}
simulator: {{type: mujoco, dt: 0.001}}
solver: {{type: qp, backend: daqp}}
contacts:                     # one entry per foot frame; length/width of the sole [m]
{contacts}
tasks:
  - {{name: com, type: com, K: 3000, D: 1000, weight: 10.0}}
  - {{name: posture, type: joint, joints: all, K: 30, D: 1, weight: 0.1}}
{feet}
"""


def starter_scenario(name: str, robot_name: str, robot: RobotModel) -> str:
    """The text of a commented starter scenario for ``robot`` (:func:`fixed_base_starter`
    for a fixed base)."""
    if not robot.floating_base:
        return fixed_base_starter(name, robot_name, robot)
    import pinocchio as pin

    links = (pin.FrameType.BODY, pin.FrameType.OP_FRAME)
    soles = [f.name for f in robot.model.frames if "sole" in f.name and f.type in links] or [
        "<your_foot_frame>"
    ]
    contacts = "\n".join(
        f"  - {{frame: {f}, type: surface, length: 0.18, width: 0.11, mu: 0.7}}" for f in soles
    )
    feet = "\n".join(
        f"  - {{name: foot_{i}, type: cartesian, frame: {f}, K: [3000, 3000, 3000, 300, 300, 300],\n"
        f"     D: [300, 300, 300, 5, 5, 5], weight: 100.0}}"
        for i, f in enumerate(soles)
    )
    return _FLOATING.format(name=name, robot=robot_name, contacts=contacts, feet=feet)


def fixed_base_starter(
    name: str, robot_name: str, robot: RobotModel, dt: float = 1e-3, integrator: str = "rk4"
) -> str:
    """A starter for a fixed-base robot: a Cartesian position task on the deepest frame and a
    posture task, from :func:`mptc.starter_design.design_starter` (posture, axes, gains)."""
    d: StarterDesign = design_starter(robot, dt, integrator)
    offsets = {j: float(x) for j, x in d.q_offset.items() if abs(x) > 1e-9}
    if offsets:
        body = ", ".join(f"{j}: {x:.4f}" for j, x in offsets.items())
        offset = f"\n  q_offset: {{{body}}}"
        comment = f"\n  # {d.posture_note}"
    else:
        offset, comment = "", ""
    goal = np.zeros(3)  # a position reference is 3-D (world), whatever the task's axes
    goal["xyz".index(d.axes[0])] = d.goal_m
    return _FIXED.format(
        name=name,
        robot=robot_name,
        frame=d.frame,
        axes="[" + ", ".join(d.axes) + "]",
        K_tip=d.K_tip,
        K_posture=d.K_posture,
        goal="[" + ", ".join(f"{g:.4g}" for g in goal) + "]",
        goal_cm=100 * d.goal_m,
        axis0=d.axes[0],
        offset=offset,
        offset_comment=comment,
        dt=dt,
        integrator=integrator,
        fraction=d.target_fraction,
        fmin=d.min_fraction,
        note=d.gain_note,
    )
