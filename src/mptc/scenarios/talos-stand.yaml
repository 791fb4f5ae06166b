# Talos (nv = 38) standing in MuJoCo on both feet, 1 kHz control, the CoM swaying +-5 cm
# laterally at 0.5 Hz. QP of eq. (50) over joint torques and the two sole wrenches, PWOW
# weighting; the feet are strongly weighted 6-D MPTC tasks (soft stance, as in the paper).
# Compare with --controller id.
name: talos-stand
description: >
  Talos standing in MuJoCo, CoM sways +-5 cm laterally at 0.5 Hz for 10 s, feet fixed;
  CoM, angular momentum, torso, posture and both feet in one QP with sole contacts.
robot: talos
duration: 10.0
weighting: pwow
initial_state: {q: reference}
simulator:
  type: mujoco
  dt: 0.001          # control period [s]
  substeps: 1
  ground: {friction: 1.0}
# joint_limits on (issue 20): the grippers rest at their stops, whose bounds then keep
# them there (without the bounds they sat 2.6e-4 rad beyond); the bounds and the one-step
# check are compiled, see README "Speed"
solver: {type: qp, backend: daqp, rigid_contacts: false, torque_limits: true, joint_limits: true}
# the base of a fallen Talos: below 0.6 m (of 1.02 m standing)
fall_height: 0.6
contacts:
  # Talos soles are about 0.21 m x 0.13 m (foot plate of talos_reduced.urdf); the QP uses a
  # slightly smaller sole so the centre of pressure keeps a margin from the edges; MuJoCo's
  # collision box (box) is the foot plate itself
  - {name: left_sole, frame: left_sole_link, type: surface,
     box: &talos_foot {size: [0.214, 0.134, 0.02], center: [-0.0066, 0.0]},
     length: 0.18, width: 0.11, mu: 0.7, f_min: 10}
  - {name: right_sole, frame: right_sole_link, type: surface, box: *talos_foot,
     length: 0.18, width: 0.11, mu: 0.7, f_min: 10}
tasks:
  - name: com
    type: com
    K: 3000                # [N/m]
    D: 1000                # [Ns/m]
    weight: 10.0
    reference: {type: sine, offset: reference, amplitude: [0.0, 0.05, 0.0], frequency: 0.5,
                ramp: 1.0}
  - name: angular_momentum
    type: angular_momentum
    K: 1
    D: 5
    weight: 0.1
    id_gains: {kp: 1, kd: 5}
  - name: torso
    type: cartesian
    frame: torso_2_link
    axes: [rx, ry, rz]
    K: 300                 # [Nm/rad]
    D: 40
    weight: 1.0
  # posture in two tasks (like the paper's TORO experiment): the light upper-body joints
  # (grippers: (M^-1)_jj ~ 900 1/(kg m^2)) need small damping for a 1 kHz sampled loop
  - name: posture_legs
    type: joint
    joints: ["leg_*"]
    K: 50                  # [Nm/rad]
    D: 5                   # [Nms/rad]
    weight: 0.1
  - name: posture_upper
    type: joint
    joints: ["torso_*", "arm_*", "gripper_*", "head_*"]
    K: 30
    D: 0.5
    weight: 0.1
  - name: left_foot
    type: cartesian
    frame: left_sole_link
    K: [3000, 3000, 3000, 300, 300, 300]
    D: [300, 300, 300, 30, 30, 30]
    weight: 100.0
  - name: right_foot
    type: cartesian
    frame: right_sole_link
    K: [3000, 3000, 3000, 300, 300, 300]
    D: [300, 300, 300, 30, 30, 30]
    weight: 100.0
