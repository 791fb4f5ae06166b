# Interaction (issue 13): the Panda hand moves 14 cm forward to a target behind a stiff wall
# the controller knows nothing about (no contact in its model or its solver): the wall stops
# the hand frame 9 cm short of it. Contacts are those of the Panda's own collision meshes
# (hand and fingers) with the wall.
# Compare: mptc run panda-wall --controller mptc,id,pdplus
name: panda-wall
description: >
  Panda hand moves 14 cm forward to a target behind an unexpected stiff wall that stops it
  9 cm short (MuJoCo); peak contact force, energy into the wall, transitions / stability.
robot: panda
duration: 2.5
weighting: pwow
initial_state: {q: reference}
simulator:
  type: mujoco
  dt: 0.001          # control period [s]
  substeps: 1
  obstacles:
    # the wall's face at x = 0.40 m; the hand's collision meshes reach it with the hand frame
    # at x = 0.356 m, the target is x = 0.447 m
    - {name: wall, type: box, pos: [0.42, 0.0, 0.55], size: [0.02, 0.3, 0.25],
       timeconst: 0.002, dampratio: 1.0, friction: 0.5}
tasks:
  - name: hand
    type: cartesian
    frame: panda_hand
    K: [1000, 1000, 1000, 60, 60, 60]       # [N/m], [Nm/rad]
    D: [80, 80, 80, 4, 4, 4]                # [Ns/m], [Nms/rad]
    position: {type: min_jerk, start: reference, goal: [0.14, 0.0, 0.0], goal_is_offset: true,
               t_start: 0.2, duration: 1.0}
    orientation: {rpy: reference}
  - name: posture
    type: joint
    joints: all
    K: 20
    D: 4
    weight: 0.1
