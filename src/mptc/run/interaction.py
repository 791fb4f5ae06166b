"""Interaction of a robot with its world in a MuJoCo run: what it logs per tick
(:class:`InteractionRecorder`) and the metrics of it (:func:`interaction_metrics`).

Everything here is measured in the simulation, not taken from the controller: the
robot-obstacle contacts from MuJoCo's contact forces (``mj_contactForce``) and the contact
points' velocities at every MuJoCo step (:meth:`MujocoSimulator.obstacle_contacts`: per
control period the forces at its first step, the mean power, the peak force and the make /
break transitions over all its steps); a grab's force from the state MuJoCo integrated, at
each period's first step (:meth:`MujocoSimulator.grab_samples`). The energies are the sums
of the logged mean powers times the logged period: exact with ``log_every: 1`` (the
built-ins); with ``log_every`` n they count one period in n, as the peak and transitions do.

Signs: power and energy are positive *into the environment*. For an obstacle,
P = sum_c f_c . v_c with f_c the force the robot exerts on the obstacle at contact c and v_c
the velocity of the robot's contact point. For a grab, the person's force F on the robot at
the frame moving with v: F . v is the power the person delivers to the robot (``grab_power``
in the log), so the energy into the person is -int F . v dt (``energy_into_person_J``); the
work the person does on the robot is its negative.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mptc.run.recorders import Log
from mptc.scenarios.spec import RunSpec
from mptc.sim.interaction import CONTACT_FORCE_N, Grab

#: after the first contact, breaks within this window [s] are the impact, not chatter
SETTLE_S = 0.2
#: cut-off [Hz] of the contact force's high-frequency content (as the sweep's torque power)
HF_CUTOFF_HZ = 20.0
#: the final contact force is the mean over this last part of the run [s]
FINAL_WINDOW_S = 0.1


class InteractionRecorder:
    """Per tick, for the n_o obstacles of the simulator (``sim.obstacle_names`` order) and the
    n_g grabs of the run (event order): see docs/logs.md."""

    def __init__(self, sim: Any, grabs: list[Grab]) -> None:
        self.sim = sim
        self.grabs = [g.name for g in grabs]
        n_o, n_g = len(sim.obstacle_names), len(grabs)
        self.shapes: dict[str, tuple[int, ...]] = {}
        if n_o:
            self.shapes |= {
                "obstacle_force": (n_o, 3),
                "obstacle_normal_force": (n_o,),
                "obstacle_points": (n_o,),
                "obstacle_power": (n_o,),
                "obstacle_peak_force": (),
                "obstacle_transitions": (),
            }
        if n_g:
            self.shapes |= {
                "grab_force": (n_g, 3),
                "grab_hand": (n_g, 3),
                "grab_pos": (n_g, 3),
                "grab_power": (n_g,),
            }

    def record(
        self, log: Log, row: int, t: float, q: np.ndarray, v: np.ndarray, qdd: np.ndarray, res: Any
    ) -> None:
        if "obstacle_force" in self.shapes:
            s = self.sim.obstacle_contacts()
            log["obstacle_force"][row] = s.force
            log["obstacle_normal_force"][row] = s.normal_force
            log["obstacle_points"][row] = s.points
            log["obstacle_power"][row] = s.power
            log["obstacle_peak_force"][row] = s.peak_force
            log["obstacle_transitions"][row] = s.transitions
        if self.grabs:
            samples = self.sim.grab_samples()
            for k, name in enumerate(self.grabs):
                g = samples.get(name)
                if g is None:  # not holding: no force, no hand
                    log["grab_hand"][row, k] = log["grab_pos"][row, k] = np.nan
                    continue
                log["grab_force"][row, k] = g.force
                log["grab_hand"][row, k] = g.hand
                log["grab_pos"][row, k] = g.pos
                log["grab_power"][row, k] = float(g.force @ g.vel)

    def overlay(self, log: Log, row: int) -> dict[str, float] | None:
        return None


def interaction_recorder(built: RunSpec) -> InteractionRecorder | None:
    """The recorder of a run whose simulator has obstacles or whose events grab the robot."""
    sim = built.simulator
    grabs = [e for e in built.schedule.perturbations() if isinstance(e, Grab)]
    if not getattr(sim, "obstacle_names", None) and not grabs:
        return None
    return InteractionRecorder(sim, grabs)


def contact_transitions(transitions: np.ndarray) -> int:
    """The make / break changes after the first make, from the changes counted per period
    (``obstacle_transitions``: the first make is one of them)."""
    total = int(np.asarray(transitions).sum())
    return max(total - 1, 0)


def contact_stable(
    t: np.ndarray, in_contact: np.ndarray, transitions: np.ndarray, settle_s: float = SETTLE_S
) -> bool | None:
    """Whether the contact holds from ``settle_s`` after the first contact to the end: in
    contact at every logged tick then, and no make / break in any period then (None: never
    in contact; False also when the run ends within the settle window)."""
    flags = np.asarray(in_contact, bool)
    if not flags.any():
        return None
    t0 = float(t[int(np.argmax(flags))]) + settle_s
    after = t >= t0
    changes = np.asarray(transitions)[after]
    return bool(after.any() and flags[after].all() and not changes.any())


def energy(power: np.ndarray, dt: float) -> float:
    """Rectangle sum [J] of a logged power [W] (rows ``dt`` [s] apart), every column."""
    return float(np.sum(power) * dt)


def max_displacement(pos: np.ndarray) -> float:
    """The largest distance [m] of a held frame from where it was grabbed (its first logged
    position of each grab; NaN rows: not held), over the grabs."""
    best = 0.0
    for k in range(pos.shape[1]):
        held = pos[:, k][np.isfinite(pos[:, k]).all(axis=1)]
        if len(held):
            best = max(best, float(np.linalg.norm(held - held[0], axis=1).max()))
    return best


def interaction_metrics(built: RunSpec, log: Log) -> dict:
    """Metrics of a run with obstacles and/or grabs (docs/logs.md): peak contact force,
    energies into the environment (positive into it), contact transitions and stability,
    high-frequency content of the contact force; peak grab force and energy into the person."""
    from mptc.sweep.trial import high_frequency_power

    t = log["t"]
    dt = built.settings.log_dt
    out: dict[str, Any] = {}
    e_env = 0.0
    if "obstacle_normal_force" in log:
        normal = log["obstacle_normal_force"].sum(axis=1)
        flags = log["obstacle_peak_force"] > CONTACT_FORCE_N  # touched in the period
        first = float(t[int(np.argmax(flags))]) if flags.any() else None
        after = t >= first if first is not None else np.zeros(len(t), bool)
        final = t >= (t[-1] - FINAL_WINDOW_S) if len(t) else after
        e_obst = energy(log["obstacle_power"], dt)
        e_env += e_obst
        out |= {
            "peak_contact_force_N": float(log["obstacle_peak_force"].max()) if len(t) else 0.0,
            "final_contact_force_N": float(normal[final].mean()) if len(t) else 0.0,
            "energy_into_obstacles_J": e_obst,
            "first_contact_s": first,
            "contact_transitions": contact_transitions(log["obstacle_transitions"]),
            "contact_stable": contact_stable(
                t, normal > CONTACT_FORCE_N, log["obstacle_transitions"]
            ),
            "contact_force_hf_rms_N": float(
                np.sqrt(high_frequency_power(normal[after][:, None], dt, HF_CUTOFF_HZ))
            ),
        }
    if "grab_force" in log:
        f = np.linalg.norm(log["grab_force"], axis=2)
        e_person = -energy(log["grab_power"], dt)
        e_env += e_person
        out |= {
            "peak_grab_force_N": float(f.max()) if len(t) else 0.0,
            "max_grab_displacement_m": max_displacement(log["grab_pos"]),
            "energy_into_person_J": e_person,
        }
    out["energy_into_environment_J"] = e_env
    return out


__all__ = [
    "CONTACT_FORCE_N",
    "SETTLE_S",
    "HF_CUTOFF_HZ",
    "InteractionRecorder",
    "interaction_recorder",
    "interaction_metrics",
    "contact_transitions",
    "contact_stable",
    "energy",
    "max_displacement",
]
