"""The simulator interface every closed loop (:func:`mptc.run.simulate`) is written against.

A simulator owns the plant's state and time and speaks Pinocchio's conventions only
(q: nq, v and accelerations: nv, base first as in ``RobotModel``; torques of the actuated
joints: n_act, ``robot.joint_names`` order). One call of :meth:`Simulator.step` is one control
period ``dt``: the loop reads ``state()``, asks the controller, ``step(tau_act)``, then reads
``acceleration()`` / ``applied_torque()`` of that step for the Lyapunov analysis (eqs. 31-33).

Implementations: :class:`mptc.sim.pinocchio_sim.PinocchioSimulator` (ABA forward dynamics of
eq. 3, fixed base) and :class:`mptc.sim.mujoco_sim.MujocoSimulator` (contacts). A new one
needs nothing but these members (``isinstance(sim, Simulator)`` checks they exist).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Protocol, runtime_checkable

import numpy as np

from mptc.sim.events import ExternalWrench, TorqueOffset

#: A controller as a simulator sees it: (q, v, t) -> actuated joint torques [Nm] (n_act,).
TorqueFn = Callable[[np.ndarray, np.ndarray, float], np.ndarray]


class StepClock:
    """Simulated time counted in steps: ``time = t0 + k dt`` with ``t0 = 0`` whenever the reset
    time is a multiple of ``dt``, so that after k steps from t = 0 it is ``k * dt`` exactly (the
    loop's tick time; summing dt would drift by round-off and move window edges by a tick)."""

    __slots__ = ("dt", "_t0", "_k")

    def __init__(self, dt: float) -> None:
        self.dt = float(dt)
        self._t0, self._k = 0.0, 0

    def reset(self, t: float) -> None:
        n = round(t / self.dt)
        if abs(t - n * self.dt) <= 1e-9 * self.dt:
            self._t0, self._k = 0.0, int(n)
        else:
            self._t0, self._k = float(t), 0

    def tick(self) -> None:
        self._k += 1

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return self._t0 + self._k * self.dt


@runtime_checkable
class Simulator(Protocol):
    """A plant advanced one control period at a time (Pinocchio conventions, SI units).

    * ``dt``: control period [s], the length of one :meth:`step`.
    * ``time``: simulated time [s] (``t`` of :meth:`reset` plus ``dt`` per step, counted in
      steps so that it equals ``k * dt`` exactly and event windows open on the same tick as
      the loop's ``t = k * dt``).
    * ``reset(q, v, t)``: set state and time (q: nq, v: nv); the perturbations of
      :meth:`perturb` stay.
    * ``step(tau_act)``: advance ``dt`` under the actuated joint torques ``tau_act`` [Nm]
      (n_act), held over the step unless the simulator re-evaluates a controller inside it
      (:class:`StageController`).
    * ``state()``: (q, v) now; arrays the simulator does not modify later (do not modify them).
    * ``acceleration()``: qdd (nv) of the last step at the state it started from, i.e. what
      ``state()`` returned before the step under the torques that acted.
    * ``applied_torque()``: generalized torque (nv) that acted at the start of the last step:
      motor torques plus the perturbations (TorqueOffset, J^T w of ExternalWrench) and the
      simulator's own joint forces; see each simulator for what else it counts.
    * ``perturb(events)``: from now on apply these windowed events by themselves, each over
      [start, end) of ``time`` (replaces the previous list; TorqueOffset: n_act entries).
      Raises :class:`~mptc.errors.ConfigurationError` (wrong size) or an
      :class:`~mptc.errors.UnknownFrameError`.
    """

    dt: float

    @property
    def time(self) -> float: ...

    def reset(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> None: ...

    def step(self, tau_act: np.ndarray) -> None: ...

    def state(self) -> tuple[np.ndarray, np.ndarray]: ...

    def acceleration(self) -> np.ndarray: ...

    def applied_torque(self) -> np.ndarray: ...

    def perturb(self, events: Iterable[TorqueOffset | ExternalWrench]) -> None: ...


@runtime_checkable
class StageController(Protocol):
    """A simulator that can evaluate the controller inside a step (e.g. at the RK4 stages of
    :class:`~mptc.sim.pinocchio_sim.PinocchioSimulator`): continuous-time control instead of a
    zero-order hold. ``controller`` is a :data:`TorqueFn` or None (hold ``tau_act``);
    :func:`mptc.run.simulate` sets it for the run and restores it afterwards."""

    controller: TorqueFn | None


@runtime_checkable
class ContactSimulator(Simulator, Protocol):
    """A simulator with ground contacts: measured wrenches and what touches the floor.

    * ``contact_wrenches(frames)``: {sole frame: ground wrench [f (N); torque (Nm)] in world
      axes at the frame origin} of the last step.
    * ``touching_floor()``: names of the bodies in contact with the floor now.
    * ``sole_body_names``: the bodies that carry the sole contacts (any other body on the
      floor is a fall).
    """

    sole_body_names: frozenset[str]

    def contact_wrenches(self, frames: list[str] | None = None) -> dict[str, np.ndarray]: ...

    def touching_floor(self) -> set[str]: ...


__all__ = ["StepClock", "Simulator", "StageController", "ContactSimulator", "TorqueFn"]
