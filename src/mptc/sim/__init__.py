"""Simulators behind one protocol (:mod:`mptc.sim.base`): Pinocchio forward dynamics (fixed
base, :mod:`mptc.sim.pinocchio_sim`), MuJoCo with contacts (:mod:`mptc.sim.mujoco_sim`,
built by :mod:`mptc.sim.mujoco_build`), and the events they share (:mod:`mptc.sim.events`)."""
