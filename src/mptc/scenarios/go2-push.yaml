# Unitree Go2 standing in MuJoCo on four ball feet; the base is pushed with impulses of
# increasing size (one run per impulse and direction) until it falls; the run reports the
# largest push it survived in each direction. Same stack and QP as go2-stand (CoM held
# still). Compare with --controller id.
name: go2-push
description: >
  Unitree Go2 standing in MuJoCo on four point contacts; the base is pushed frontally and
  laterally (push_test) with increasing impulses; reports the largest survived push.
robot: go2
duration: 3.0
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
    reference: {type: constant, value: reference}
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
push_test:
  frame: base
  directions: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]   # frontal, lateral (world axes)
  at: 1.0                     # [s]
  duration: 0.1               # [s]
  impulses: [2, 4, 6, 8, 10, 12, 15, 20]   # [Ns] (16.1 kg: 10 Ns is 0.6 m/s)
