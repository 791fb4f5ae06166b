# Talos walking under compound plant errors: MPTC against ID and FD-PTC (paired trials).
name: robustness-walk
description: >
  talos-walk shortened to six steps (about 8.3 s), every task MPTC, ID or FD-PTC, or the
  paper's hybrid (MPTC feet, the rest ID), with the
  plant heavier than the model, joint friction and a softer ground together, and one random
  horizontal pelvis push per trial during the stepping.
scenario: talos-walk
set: ["walking.steps=6"]
trials: 200
seed: 2027
variants:
  - {name: mptc, controller: mptc}
  - {name: id, controller: id}
  - {name: fd-ptc, controller: mptc, set: ["granularity=fully_decoupled"]}
  # ID with the impedance of the MPTC tasks on every task: talos-walk's own id_gains for
  # angular momentum, torso and postures dropped, so ID's gains are matched to K, D at the
  # first state (`mptc sweep gains robustness-walk --variant id-matched` checks it; the
  # README's rows ran with the angular-momentum task's hand-set kp 1, kd 5: docs/sweep.md)
  - name: id-matched
    controller: id
    set: ["tasks.1.id_gains=null", "tasks.2.id_gains=null", "tasks.3.id_gains=null",
          "tasks.4.id_gains=null"]
  # the paper's simulation setup (Sec. V-B): MPTC feet, ID for DCM, momentum, torso, posture
  - {name: mptc-feet, controller: null}
perturbations:
  simulator.plant.mass_scale: {uniform: [1.0, 1.25]}
  simulator.plant.coulomb_friction: {uniform: [0.0, 3.0]}      # [Nm]
  simulator.ground.timeconst: {choice: [0.005, 0.02, 0.04]}     # [s]
push:
  frame: base_link
  start: {uniform: [1.5, 6.0]}     # [s]
  duration: 0.1                    # [s]
  force: {uniform: [50.0, 250.0]}  # [N]
