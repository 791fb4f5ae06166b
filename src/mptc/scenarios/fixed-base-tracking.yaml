# Conflicting tracking (eqs. 46-47): the stack of fixed-base-conflicting with moving,
# mutually inconsistent references. Vdot_cmd_err = xdot_ref^T Psi E_T f_des is generally
# non-zero even under PWOW; the run reports it rather than hiding it.
name: fixed-base-tracking
description: >
  Talos left leg; joint tasks A and B follow sinusoids, the sole follows a vertical
  sinusoid that is inconsistent with them.
robot: talos_left_leg
duration: 4.0
weighting: pwow
initial_state: {q: reference}
simulator: {type: pinocchio, dt: 0.0005, integrator: rk4}
tasks:
  - name: A
    type: joint
    joints: [leg_left_1_joint, leg_left_2_joint, leg_left_3_joint]
    K: 300
    D: [40, 20, 10]
    reference: {type: sine, offset: reference, amplitude: [0.1, 0.1, 0.2], frequency: 0.5}
  - name: B
    type: joint
    joints: [leg_left_4_joint, leg_left_5_joint, leg_left_6_joint]
    K: 40
    D: 2
    reference: {type: sine, offset: reference, amplitude: [0.3, 0.1, 0.05], frequency: 0.5,
                phase: 1.0}
  - name: foot
    type: cartesian
    frame: left_sole_link
    K: [2000, 2000, 2000, 100, 100, 100]
    D: [500, 500, 500, 20, 20, 20]
    position: {type: sine, offset: reference, amplitude: [0.05, 0.0, 0.06], frequency: 0.7}
    orientation: {rpy: reference}
