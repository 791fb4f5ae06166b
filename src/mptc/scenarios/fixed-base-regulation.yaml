# Paper Fig. 2: fully determined, non-conflicting regulation on a 6-DoF leg.
# Two joint tasks cover all joints (T square and invertible, E_T = 0), so the task error
# dynamics decouple exactly: a group sitting at its setpoint is not moved by events that
# hit the other group. The decoupling checks compare against twin runs without the event.
name: fixed-base-regulation
description: >
  Talos left leg (stand-in for the paper's TORO leg). Task A = hip joints 1-3, task B =
  knee and ankle joints 4-6; joints start away from their setpoints; t = 1 s velocity jump
  on A; t = 2 s B's setpoints change; torque offset tau_int on over 3-4 s.
robot: talos_left_leg
duration: 5.0
weighting: pwow
initial_state:
  q: reference
  q_offset: [0.15, -0.1, 0.2, -0.2, 0.1, 0.05]   # [rad], away from the setpoints
simulator:
  type: pinocchio
  dt: 0.001
  integrator: rk4
tasks:
  - name: A
    type: joint
    joints: [leg_left_1_joint, leg_left_2_joint, leg_left_3_joint]
    K: 300                  # [Nm/rad]
    D: [40, 20, 10]         # [Nms/rad]
    weight: 1.0
    reference: {type: constant, value: reference}   # half_sitting
  - name: B
    type: joint
    joints: [leg_left_4_joint, leg_left_5_joint, leg_left_6_joint]
    K: 40
    D: 2
    weight: 1.0
    reference: {type: constant, value: reference}
events:
  - {type: velocity_jump, name: kick_A, at: 1.0, task: A, delta: [2.0, -2.0, 2.0]}
  - type: reference_change
    name: move_B
    at: 2.0
    task: B
    reference: {type: constant, value: reference, offset: [0.3, -0.2, 0.1]}
  - {type: torque_offset, name: tau_int, start: 3.0, end: 4.0, tau: [20, 20, 20, 5, 5, 5]}
decoupling_checks:
  - {event: kick_A, group: B, window: [1.0, 2.0]}
  - {event: move_B, group: A, window: [2.0, 3.0]}
