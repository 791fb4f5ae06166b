# Talos standing under model error and random pushes: MPTC against ID and FD-PTC (paired
# trials: trial i of every controller sees the same plant and the same push).
name: robustness-stand
description: >
  Talos standing (talos-stand, 4 s) with the plant heavier than the model, joint friction,
  a softer or harder ground and one random horizontal push at the pelvis per trial.
scenario: talos-stand
duration: 4.0
trials: 200
seed: 2026
variants:
  - {name: mptc, controller: mptc}
  - {name: id, controller: id}
  - {name: fd-ptc, controller: mptc, set: ["granularity=fully_decoupled"]}
  # FD-PTC with each row's damping designed from its own inertia (critically damped rows;
  # the stiffnesses and weights of talos-stand; the angular momentum task keeps its D)
  - name: fd-ptc-ratio
    controller: mptc
    set: ["granularity=fully_decoupled", "tasks.0.D=null", "tasks.0.damping_ratio=1", "tasks.2.D=null", "tasks.2.damping_ratio=1", "tasks.3.D=null", "tasks.3.damping_ratio=1", "tasks.4.D=null", "tasks.4.damping_ratio=1", "tasks.5.D=null", "tasks.5.damping_ratio=1", "tasks.6.D=null", "tasks.6.damping_ratio=1"]
perturbations:
  simulator.plant.mass_scale: {uniform: [1.0, 1.25]}
  simulator.plant.coulomb_friction: {uniform: [0.0, 3.0]}      # [Nm]
  simulator.ground.timeconst: {choice: [0.005, 0.02, 0.04]}     # [s]
push:
  frame: base_link
  start: {uniform: [1.0, 2.5]}     # [s]
  duration: 0.1                    # [s]
  force: {uniform: [100.0, 500.0]} # [N]
