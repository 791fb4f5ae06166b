# ODRI Solo-12 (2.5 kg, nv = 18) standing on its four ball feet in MuJoCo, 1 kHz control,
# the CoM swaying +-1 cm laterally at 0.5 Hz for 10 s. Point contacts (force only, world
# axes) at the ball centres; MuJoCo builds a ball of the given radius there. Compare with
# --controller id.
name: solo12-stand
description: >
  ODRI Solo-12 quadruped standing in MuJoCo on four point contacts (ball feet), CoM sways
  +-1 cm laterally at 0.5 Hz for 10 s; CoM, base orientation, posture and feet in one QP.
robot: solo12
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
  # the foot frames are the balls' centres (solo12.urdf's solo_foot.stl, radius 0.016 m)
  - &solo_foot {name: FL, frame: FL_FOOT, type: point, radius: 0.016, mu: 0.7, f_min: 0.5}
  - {<<: *solo_foot, name: FR, frame: FR_FOOT}
  - {<<: *solo_foot, name: HL, frame: HL_FOOT}
  - {<<: *solo_foot, name: HR, frame: HR_FOOT}
tasks:
  # gains ~ Talos's per kg of robot (Talos: CoM K 3000 N/m, D 1000 Ns/m for 90 kg)
  - name: com
    type: com
    K: 100                 # [N/m]
    D: 30                  # [Ns/m]
    weight: 10.0
    reference: {type: sine, offset: reference, amplitude: [0.0, 0.01, 0.0], frequency: 0.5,
                ramp: 1.0}
  - name: base_orientation
    type: cartesian
    frame: base_link
    axes: [rx, ry, rz]
    K: 5                   # [Nm/rad]
    D: 0.5
    weight: 1.0
  - name: posture
    type: joint
    joints: all
    K: 1                   # [Nm/rad]
    D: 0.05                # [Nms/rad]
    weight: 0.1
  - &solo_foot_task {name: FL_foot, type: cartesian, frame: FL_FOOT, axes: [x, y, z],
                     K: 100, D: 10, weight: 100.0}
  - {<<: *solo_foot_task, name: FR_foot, frame: FR_FOOT}
  - {<<: *solo_foot_task, name: HL_foot, frame: HL_FOOT}
  - {<<: *solo_foot_task, name: HR_foot, frame: HR_FOOT}
