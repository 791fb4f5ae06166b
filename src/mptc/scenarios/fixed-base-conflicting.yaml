# Paper Fig. 3: over-determined (conflicting) regulation: the joint tasks of Fig. 2 plus a
# 6-D Cartesian task on the sole whose setpoint is not reachable with the joint setpoints.
# Under PWOW (eq. 41) V decreases monotonically and Vdot_cmd_err = 0 (eq. 43); run with
# --weighting identity for the contrast of eq. (40).
name: fixed-base-conflicting
description: >
  Talos left leg; joint tasks A (joints 1-3) and B (joints 4-6) as in Fig. 2 plus a 6-D
  Cartesian task on left_sole_link, all psi = 1; regulation to an equilibrium.
robot: talos_left_leg
duration: 3.0
weighting: pwow
initial_state:
  q: reference
  q_offset: [0.15, -0.1, 0.2, -0.2, 0.1, 0.05]
simulator: {type: pinocchio, dt: 0.0005, integrator: rk4}
tasks:
  - {name: A, type: joint, joints: [leg_left_1_joint, leg_left_2_joint, leg_left_3_joint],
     K: 300, D: [40, 20, 10], weight: 1.0}
  - {name: B, type: joint, joints: [leg_left_4_joint, leg_left_5_joint, leg_left_6_joint],
     K: 40, D: 2, weight: 1.0}
  - name: foot
    type: cartesian
    frame: left_sole_link
    axes: [x, y, z, rx, ry, rz]
    K: [2000, 2000, 2000, 100, 100, 100]   # [N/m, Nm/rad]
    D: [500, 500, 500, 20, 20, 20]         # [Ns/m, Nms/rad]
    weight: 1.0
    # setpoint: the sole pose at half_sitting moved 8 cm forward, 5 cm up, tilted 0.2 rad:
    # not consistent with the joint setpoints, so the tasks conflict
    position: {type: constant, value: reference, offset: [0.08, 0.0, 0.05]}
    orientation: {rpy: reference, rpy_offset: [0.0, 0.2, 0.0]}
