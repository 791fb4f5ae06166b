# The paper's TORO walking experiment (Sec. V-B, Fig. 5) on Talos in MuJoCo: six steps of
# 0.15 m with T_SS = 0.9 s, T_DS = 0.3 s and *separate* MPTC tasks for the feet (6-D), the
# torso orientation (3-D), the leg joints, the waist and the upper body; the DCM controller and
# the angular momentum regularisation as in the simulations (ID law: they command momentum
# rates, not a task force). The plant has what the paper blames TORO's tracking errors on:
# torque offsets and joint friction (per joint, simulator.plant; the controller's model knows
# neither).
name: talos-walk-experiment
description: >
  The paper's TORO experiment (Fig. 5): Talos walks six 0.15 m steps (T_SS = 0.9 s,
  T_DS = 0.3 s), all-MPTC stack (feet, torso, leg, waist and upper-body posture) with DCM and
  angular momentum control, against a plant with torque offsets and joint friction.
robot: talos
weighting: pwow
initial_state: {q: reference}
simulator:
  type: mujoco
  dt: 0.001
  substeps: 1
  ground: {friction: 1.0}
  plant:
    # torque offsets [Nm]: a few Nm on the legs and the waist (a torque sensor's offset, an
    # imperfect gravity/cogging compensation), signs varied per joint
    torque_offset:
      leg_left_1_joint: 2.0
      leg_left_2_joint: -3.0
      leg_left_3_joint: 2.5
      leg_left_4_joint: 4.0
      leg_left_5_joint: -2.0
      leg_left_6_joint: 1.5
      leg_right_1_joint: -1.5
      leg_right_2_joint: 3.0
      leg_right_3_joint: -2.0
      leg_right_4_joint: 3.5
      leg_right_5_joint: 2.5
      leg_right_6_joint: -1.0
      torso_1_joint: 2.0
      torso_2_joint: -2.0
    # joint friction: Coulomb [Nm] (MuJoCo frictionloss) and viscous [Nms/rad]
    coulomb_friction: {"leg_*": 2.0, "torso_*": 2.0, "arm_*": 1.0}
    viscous_friction: {"leg_*": 0.5, "torso_*": 0.5, "arm_*": 0.2}
solver: {type: qp, backend: daqp, joint_limits: true}
walking:
  steps: 6
  step_length: 0.15        # [m]
  t_ss: 0.9                # [s]
  t_ds: 0.3                # [s]
  t_init: 0.5
  t_final: 1.0
  first_side: left
  apex_height: 0.05        # [m]
  contact_ramp: 0.04       # [s]
contacts:
  - {name: left_sole, frame: left_sole_link, type: surface, length: 0.18, width: 0.11, mu: 0.7, f_min: 10}
  - {name: right_sole, frame: right_sole_link, type: surface, length: 0.18, width: 0.11, mu: 0.7, f_min: 10}
tasks:
  - {name: dcm, type: dcm, law: id, k_xi: 3.0, K: 1, D: 1, weight: 10.0}
  - {name: angular_momentum, type: angular_momentum, law: id, K: 1, D: 5, id_gains: {kp: 1, kd: 5},
     weight: 0.1}
  - name: torso
    type: cartesian
    frame: torso_2_link
    axes: [rx, ry, rz]
    K: 300                 # [Nm/rad]
    D: 40                  # [Nms/rad]
    orientation: {rpy: reference, follow_heading: true}
    weight: 1.0
  - {name: posture_legs, type: joint, joints: ["leg_*"], K: 50, D: 5, weight: 0.05}
  - {name: posture_waist, type: joint, joints: ["torso_*"], K: 100, D: 10, weight: 0.05}
  - {name: posture_upper, type: joint, joints: ["arm_*", "gripper_*", "head_*"], K: 30, D: 0.5,
     weight: 0.05}
  - name: left_foot
    type: foot
    side: left
    K: [3000, 3000, 3000, 300, 300, 300]   # [N/m, Nm/rad]
    D: [300, 300, 300, 5, 5, 5]            # [Ns/m, Nms/rad]
    weight: 100.0
  - name: right_foot
    type: foot
    side: right
    K: [3000, 3000, 3000, 300, 300, 300]
    D: [300, 300, 300, 5, 5, 5]
    weight: 100.0
