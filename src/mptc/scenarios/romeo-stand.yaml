# Aldebaran Romeo (romeo_small.urdf: 40.5 kg, nv = 37) standing in MuJoCo on both feet,
# 1 kHz control, the CoM swaying +-3 cm laterally at 0.5 Hz for 10 s. Romeo's collision
# meshes are COLLADA files MuJoCo cannot read (dropped): the declared sole boxes are its only
# geometry that touches the floor. Each sole is centred 3 cm in front of the sole frame
# (under the middle of the foot). Compare with --controller id.
name: romeo-stand
description: >
  Aldebaran Romeo humanoid standing in MuJoCo, CoM sways +-3 cm laterally at 0.5 Hz for
  10 s; CoM, torso, posture and feet in one QP with sole contacts.
robot: romeo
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
  # the foot (LAnkleRoll.dae) spans x in [-0.09, 0.155] m, y in +-0.06 m around the sole
  # frame: the box is the foot plate, the QP's sole a little smaller (a margin for the CoP)
  - &romeo_sole
    name: left_sole
    frame: l_sole
    offset: {xyz: [0.03, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
    type: surface
    half_lengths: [0.09, 0.05]
    box: {size: [0.22, 0.12, 0.02]}
    mu: 0.7
    f_min: 5
  - {<<: *romeo_sole, name: right_sole, frame: r_sole}
tasks:
  # gains ~ Talos's per kg of robot (Talos: CoM K 3000 N/m, D 1000 Ns/m for 90 kg)
  - name: com
    type: com
    K: 1350                # [N/m]
    D: 450                 # [Ns/m]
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
    frame: torso
    axes: [rx, ry, rz]
    K: 100                 # [Nm/rad]
    D: 15
    weight: 1.0
  # light joints (wrists: 1 / (M^-1)_jj ~ 2e-4 kg m^2) need small damping for a 1 kHz
  # sampled loop; Romeo's arm joints have small effort limits (0.6-19 Nm)
  - name: posture_legs
    type: joint
    joints: ["L*Hip*", "R*Hip*", "L*Knee*", "R*Knee*", "L*Ankle*", "R*Ankle*"]
    K: 20                  # [Nm/rad]
    D: 0.5                 # [Nms/rad]
    weight: 0.1
  - name: posture_upper
    type: joint
    joints: ["Trunk*", "*Shoulder*", "*Elbow*", "*Wrist*", "Neck*", "Head*"]
    K: 5
    D: 0.05
    weight: 0.1
  - &romeo_foot_task
    name: left_foot
    type: cartesian
    frame: left_sole
    K: [1300, 1300, 1300, 130, 130, 130]
    D: [130, 130, 130, 13, 13, 13]
    weight: 100.0
  - {<<: *romeo_foot_task, name: right_foot, frame: right_sole}
