# Talos walking under compound plant errors: MPTC feet against ID (paired trials).
name: robustness-walk
description: >
  talos-walk with the plant heavier than the model, joint friction and a softer ground
  together, and one random horizontal pelvis push per trial.
scenario: talos-walk
trials: 200
seed: 2027
variants:
  - {name: mptc, controller: null}
  - {name: id, controller: id}
perturbations:
  simulator.plant.mass_scale: {uniform: [1.0, 1.25]}
  simulator.plant.coulomb_friction: {uniform: [0.0, 3.0]}      # [Nm]
  simulator.ground.timeconst: {choice: [0.005, 0.02, 0.04]}     # [s]
push:
  frame: base_link
  start: {uniform: [2.0, 8.0]}     # [s]
  duration: 0.1                    # [s]
  force: {uniform: [50.0, 250.0]}  # [N]
