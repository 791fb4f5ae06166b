# Unitree Go2 (16.1 kg, nv = 18) standing on its four ball feet in MuJoCo, 1 kHz control,
# the CoM swaying +-2 cm laterally at 0.5 Hz for 10 s. Point contacts (force only, world
# axes) at the ball centres; MuJoCo builds a ball of the given radius there. Compare with
# --controller id.
name: go2-stand
description: >
  Unitree Go2 quadruped standing in MuJoCo on four point contacts (ball feet), CoM sways
  +-2 cm laterally at 0.5 Hz for 10 s; CoM, base orientation, posture and feet in one QP.
robot: go2
duration: 10.0
weighting: pwow
initial_state: {q: reference}
simulator:
  type: mujoco
  dt: 0.001
  substeps: 1
  ground: {friction: 1.0}
solver: {type: qp, backend: daqp, torque_limits: true, joint_limits: true}
contacts:
  # the foot frames are the balls' centres (go2.urdf's foot_convex.stl, radius ~0.022 m)
  - &go2_foot {name: FL, frame: FL_foot, type: point, radius: 0.022, mu: 0.7, f_min: 2}
  - {<<: *go2_foot, name: FR, frame: FR_foot}
  - {<<: *go2_foot, name: RL, frame: RL_foot}
  - {<<: *go2_foot, name: RR, frame: RR_foot}
tasks:
  # gains ~ Talos's per kg of robot (Talos: CoM K 3000 N/m, D 1000 Ns/m for 90 kg)
  - name: com
    type: com
    K: 600                 # [N/m]
    D: 200                 # [Ns/m]
    weight: 10.0
    reference: {type: sine, offset: reference, amplitude: [0.0, 0.02, 0.0], frequency: 0.5,
                ramp: 1.0}
  - name: base_orientation
    type: cartesian
    frame: base
    axes: [rx, ry, rz]
    K: 60                  # [Nm/rad]
    D: 8
    weight: 1.0
  - name: posture
    type: joint
    joints: all
    K: 10                  # [Nm/rad]
    D: 0.5                 # [Nms/rad]
    weight: 0.1
  - &go2_foot_task {name: FL_foot, type: cartesian, frame: FL_foot, axes: [x, y, z],
                    K: 600, D: 60, weight: 100.0}
  - {<<: *go2_foot_task, name: FR_foot, frame: FR_foot}
  - {<<: *go2_foot_task, name: RL_foot, frame: RL_foot}
  - {<<: *go2_foot_task, name: RR_foot, frame: RR_foot}
