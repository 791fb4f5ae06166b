# talos-walk plus the paper's foot push (Fig. 4): -60 N along x on the left foot over
# 2.5-2.8 s. With t_init = 0.5 s and the left foot first, the left foot swings over
# 2.34-3.14 s, so the push hits the swing foot as in the paper. Hybrid stack as in the
# paper: ID tasks for DCM tracking (linear momentum), angular momentum regularisation, torso
# orientation and posture; MPTC 6-D tasks for both feet (stance and swing); one QP with the
# two sole contacts, released and re-activated with ramps around every step.
# --controller id puts the ID law on the foot tasks too (everything else equal).
name: talos-walk-push
description: >
  talos-walk with the paper's perturbation (Fig. 4): at t = 2.5 s the left foot is pushed
  with -60 N along x for 0.3 s, while it swings (2.34-3.14 s).
robot: talos
weighting: pwow
initial_state: {q: reference}
simulator: {type: mujoco, dt: 0.001, substeps: 1, ground: {friction: 1.0}}
# joint_limits on (issue 20): the grippers rest at their stops, whose bounds then keep
# them there (without the bounds they sat 2.6e-4 rad beyond); the bounds and the one-step
# check are compiled, see README "Speed"
solver: {type: qp, backend: daqp, joint_limits: true}
walking:
  steps: 20
  step_length: 0.15        # [m]
  t_ss: 0.8                # [s]
  t_ds: 0.12               # [s]
  t_init: 0.5              # [s] so that the left foot swings over 2.34-3.14 s (see talos-walk-push)
  t_final: 1.0
  first_side: left
  apex_height: 0.05        # [m]
  contact_ramp: 0.04       # [s]
# the base of a fallen Talos: below 0.6 m (of 1.02 m standing)
fall_height: 0.6
contacts:
  - {name: left_sole, frame: left_sole_link, type: surface,
     box: &talos_foot {size: [0.214, 0.134, 0.02], center: [-0.0066, 0.0]},
     length: 0.18, width: 0.11, mu: 0.7, f_min: 10}
  - {name: right_sole, frame: right_sole_link, type: surface, box: *talos_foot,
     length: 0.18, width: 0.11, mu: 0.7, f_min: 10}
tasks:
  - {name: dcm, type: dcm, law: id, k_xi: 3.0, K: 1, D: 1, weight: 10.0}
  - {name: angular_momentum, type: angular_momentum, law: id, K: 1, D: 5, id_gains: {kp: 1, kd: 5},
     weight: 0.1}
  - name: torso
    type: cartesian
    frame: torso_2_link
    axes: [rx, ry, rz]
    law: id
    K: 300
    D: 40
    id_gains: {kp: 100, kd: 20}
    orientation: {rpy: reference, follow_heading: true}
    weight: 1.0
  - {name: posture_legs, type: joint, joints: ["leg_*"], law: id, K: 50, D: 5,
     id_gains: {kp: 30, kd: 10}, weight: 0.05}
  - {name: posture_upper, type: joint, joints: ["torso_*", "arm_*", "gripper_*", "head_*"], law: id,
     K: 30, D: 0.5, id_gains: {kp: 30, kd: 10}, weight: 0.05}
  - name: left_foot
    type: foot
    side: left
    K: [3000, 3000, 3000, 300, 300, 300]   # [N/m, Nm/rad]
    D: [300, 300, 300, 5, 5, 5]            # [Ns/m, Nms/rad]: ~critical for the light foot
    weight: 100.0
  - name: right_foot
    type: foot
    side: right
    K: [3000, 3000, 3000, 300, 300, 300]
    D: [300, 300, 300, 5, 5, 5]            # [Ns/m, Nms/rad]: ~critical for the light foot
    weight: 100.0
events:
  - type: external_wrench
    name: foot_push
    start: 2.5
    end: 2.8
    frame: left_sole_link
    wrench: [-60, 0, 0, 0, 0, 0]     # [N, Nm], world axes, at the sole frame origin
