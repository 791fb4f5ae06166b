# Interaction (issue 13): a simulated person grabs the Panda hand at t = 0.5 s, moves their
# hand 15 cm sideways over 0.5 s, holds it until t = 2 s and lets go; the arm holds a fixed
# hand pose throughout and tracks back. The person is a spring-damper (K_h 2000 N/m,
# D_h 50 N s/m) between their hand and the robot's, computed from MuJoCo's state at every
# step: the robot's hand ends up ~10 cm away (K_h / (K_h + K) of the pull).
# Compare: mptc run panda-grab --controller mptc,id,pdplus
name: panda-grab
description: >
  A simulated person (spring-damper, MuJoCo) pulls the Panda hand 15 cm sideways for 1.5 s
  and lets go; the hand tracks back. Peak force, energy into the person.
robot: panda
duration: 3.5
weighting: pwow
initial_state: {q: reference}
simulator:
  type: mujoco
  dt: 0.001          # control period [s]
  substeps: 1
events:
  - {type: grab, name: person, frame: panda_hand, start: 0.5, end: 2.0,
     stiffness: 2000, damping: 50, pull: [0.0, 0.15, 0.0], pull_time: 0.5}
tasks:
  - name: hand
    type: cartesian
    frame: panda_hand
    K: [1000, 1000, 1000, 60, 60, 60]       # [N/m], [Nm/rad]
    D: [80, 80, 80, 4, 4, 4]                # [Ns/m], [Nms/rad]
    position: {type: constant, value: reference}
    orientation: {rpy: reference}
  - name: posture
    type: joint
    joints: all
    K: 20
    D: 4
    weight: 0.1
