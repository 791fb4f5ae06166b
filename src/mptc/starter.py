"""Starter scenario files written by ``mptc new NAME --robot R``."""

from __future__ import annotations

from mptc.model import RobotModel

_FIXED = """# {name}: a starter scenario for {robot} (written by `mptc new`). Edit and run with
#   mptc check {name}.yaml     (validate without running)
#   mptc run {name}.yaml       (simulate; writes metrics.json, log.npz and plots)
# Every key is described in docs/scenarios.md. Units: rad, m, s, N, Nm.
name: {name}
description: >
  {robot}: a Cartesian position task on {frame} and a posture task, MPTC laws, PWOW weighting.
robot: {robot}
duration: 3.0                 # [s]
weighting: pwow               # pwow (eq. 41) | identity | acceleration
initial_state:
  q: reference                # the robot's reference posture
simulator:
  type: pinocchio             # forward dynamics of eq. (3)
  dt: 0.001                   # [s]
  integrator: rk4             # controller evaluated at every stage
tasks:
  - name: tip
    type: cartesian
    frame: {frame}
    axes: [x, y, z]           # any of x, y, z, rx, ry, rz
    K: 500                    # stiffness [N/m]
    D: 50                     # damping [Ns/m]
    weight: 1.0               # psi_k
    # move 5 cm along x in 1 s (minimum jerk), starting from where the frame is
    position: {{type: min_jerk, start: initial, goal: [0.05, 0.0, 0.0], goal_is_offset: true,
               t_start: 0.5, duration: 1.0}}
  - name: posture
    type: joint
    joints: all
    K: 20                     # [Nm/rad]
    D: 2                      # [Nms/rad]
    weight: 0.1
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
    """The text of a commented starter scenario for ``robot``."""
    if not robot.floating_base:
        last = robot.model.names[robot.model.njoints - 1]
        jid = robot.model.getJointId(last)
        frames = [f.name for f in robot.model.frames if f.parentJoint == jid]
        return _FIXED.format(name=name, robot=robot_name, frame=frames[-1] if frames else last)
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
