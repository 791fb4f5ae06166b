# Unitree G1 (33.3 kg, nv = 35) standing in MuJoCo on both feet, 1 kHz control, the CoM
# swaying +-3 cm laterally at 0.5 Hz for 10 s. The G1 has no sole frame: each sole is
# declared at an offset from its ankle roll link (below and in front of it, the footprint
# of the foot's four collision spheres), a new frame of the model that the foot tasks use.
# Compare with --controller id.
name: g1-stand
description: >
  Unitree G1 humanoid standing in MuJoCo, CoM sways +-3 cm laterally at 0.5 Hz for 10 s;
  soles declared by offset from the ankle links; CoM, torso, posture and feet in one QP.
robot: g1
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
  # the foot's collision spheres (radius 5 mm) span x in [-0.05, 0.12] m, y in +-0.03 m,
  # 0.03 m below the ankle roll link: the sole plane is 0.035 m below it; the QP's sole is a
  # little smaller than the footprint (the centre of pressure keeps a margin)
  - &g1_sole
    name: left_sole
    frame: left_ankle_roll_link
    offset: {xyz: [0.035, 0.0, -0.035], rpy: [0.0, 0.0, 0.0]}
    type: surface
    half_lengths: [0.075, 0.025]
    box: {size: [0.18, 0.07, 0.02]}
    mu: 0.7
    f_min: 5
  - {<<: *g1_sole, name: right_sole, frame: right_ankle_roll_link}
tasks:
  # gains ~ Talos's per kg of robot (Talos: CoM K 3000 N/m, D 1000 Ns/m for 90 kg)
  - name: com
    type: com
    K: 1100                # [N/m]
    D: 370                 # [Ns/m]
    weight: 10.0
    reference: {type: sine, offset: reference, amplitude: [0.0, 0.03, 0.0], frequency: 0.5,
                ramp: 1.0}
  - name: angular_momentum
    type: angular_momentum
    K: 1
    D: 2
    weight: 0.1
    id_gains: {kp: 1, kd: 5}
  - name: torso
    type: cartesian
    frame: torso_link
    axes: [rx, ry, rz]
    K: 100                 # [Nm/rad]
    D: 15
    weight: 1.0
  # light joints (ankle and wrist rolls: 1 / (M^-1)_jj ~ 3e-4 kg m^2) need small damping
  # for a 1 kHz sampled loop
  - name: posture_legs
    type: joint
    joints: ["*_hip_*", "*_knee_*", "*_ankle_*"]
    K: 20                  # [Nm/rad]
    D: 0.5                 # [Nms/rad]
    weight: 0.1
  - name: posture_upper
    type: joint
    joints: ["waist_*", "*_shoulder_*", "*_elbow_*", "*_wrist_*"]
    K: 10
    D: 0.1
    weight: 0.1
  - &g1_foot_task
    name: left_foot
    type: cartesian
    frame: left_sole
    K: [1000, 1000, 1000, 100, 100, 100]
    D: [100, 100, 100, 10, 10, 10]
    weight: 100.0
  - {<<: *g1_foot_task, name: right_foot, frame: right_sole}
