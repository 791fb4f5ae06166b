"""Simulator 1: forward dynamics of eq. (3) on Pinocchio (ABA), fixed-base robots.

The plant is its own :class:`~mptc.model.RobotModel` (it may be a scaled copy of the
controller's model, :meth:`RobotModel.scaled`) and adds joint friction
tau_f = -viscous * v - coulomb * tanh(v / 0.01) to the commanded torque. Actuators
saturate: the commanded torque is clipped to +-the plant's effort limits (a zero or
infinite limit: none) before it acts, as MuJoCo's ``ctrlrange`` does (``saturate=False``
turns this off); ``applied_torque`` and ``acceleration`` are those of the clipped torque.

Integrators (step ``dt`` [s]):

* ``"rk4"`` (default) -- classic 4th-order Runge-Kutta. With ``controller`` set (a
  :data:`~mptc.sim.base.TorqueFn` (q, v, t) -> tau_act, which :func:`mptc.run.simulate` sets to
  the run's controller) the controller is re-evaluated at the three later stages, as in the
  paper's "forward integration of (3) that used the computed controller torques as input":
  continuous-time control, integration error O(dt^4); the ``tau_act`` given to :meth:`step`
  is the first stage's. Without a controller ``tau_act`` is held over the step (zero-order
  hold).
* ``"semi_implicit_euler"`` -- v += dt qdd, q = integrate(q, dt v): a sampled controller with
  zero-order hold at 1/dt, like a real control loop (``controller`` is not used).

Plant errors (``plant_errors``, :class:`~mptc.sim.plant_errors.PlantErrors`): link inertia
errors on the plant's own model copy; a torque delay and actuator lag
(:mod:`mptc.sim.actuators`, one lag substep per step: h = dt) between the command and the
clipped torque, which is then held over the step (``controller`` is not re-evaluated at the RK
stages: a delayed actuator cannot act on a command not yet sent); constant torque offsets
(n_act) added after the clip, and per-joint friction (``viscous_friction`` /
``coulomb_friction`` as n_act vectors). The actuator memory is kept by a :meth:`reset` at the
current time (a velocity jump during a run) and cleared by any other reset.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import pinocchio as pin

from mptc.errors import ConfigurationError, StateError
from mptc.model import LWA, RobotModel
from mptc.reals import TIME_STEP
from mptc.sim.actuators import Actuators
from mptc.sim.base import StepClock, TorqueFn
from mptc.sim.events import (
    ExternalWrench,
    Grab,
    TorqueOffset,
    Windowed,
    active,
    check_perturbations,
)
from mptc.sim.plant_errors import PlantErrors, with_link_errors
from mptc.solvers.limits import NO_LIMIT, effort_bounds

INTEGRATORS = ("rk4", "semi_implicit_euler")


class PinocchioSimulator:
    """Integrates M qdd + C v + tau_g = tau_cmd + tau_int + tau_friction + J^T w_ext.

    Implements :class:`~mptc.sim.base.Simulator` and :class:`~mptc.sim.base.StageController`.
    ``applied_torque()`` is that whole right-hand side at the start of the last step.
    """

    def __init__(
        self,
        plant: RobotModel,
        dt: float = 1e-3,
        integrator: str = "rk4",
        viscous_friction: float | np.ndarray = 0.0,
        coulomb_friction: float | np.ndarray = 0.0,
        controller: TorqueFn | None = None,
        saturate: bool = True,
        plant_errors: PlantErrors | None = None,
    ) -> None:
        if plant.floating_base:
            raise ConfigurationError(
                f"{plant.name} has a floating base; the Pinocchio simulator handles fixed-base "
                "robots only (use the MuJoCo backend for contacts)"
            )
        if integrator not in INTEGRATORS:
            raise ConfigurationError(f"unknown integrator {integrator!r}; use one of {INTEGRATORS}")
        TIME_STEP.check(dt, "PinocchioSimulator: dt")
        errors = PlantErrors() if plant_errors is None else plant_errors
        self.plant = with_link_errors(plant, errors.links) if errors.links else plant
        self.dt = float(dt)
        self.integrator = integrator
        self.viscous = self._friction(viscous_friction, "viscous_friction")
        self.coulomb = self._friction(coulomb_friction, "coulomb_friction")
        if errors.viscous_friction is not None:  # per joint, on top of the scalar
            self.viscous = self.viscous + self._generalized_vector(
                errors.viscous_friction, "viscous_friction"
            )
        if errors.coulomb_friction is not None:
            self.coulomb = self.coulomb + self._generalized_vector(
                errors.coulomb_friction, "coulomb_friction"
            )
        self.actuators = Actuators(self.dt, 1, errors.torque_delay, errors.actuator_bandwidth)
        self._offset: np.ndarray | None = None  # constant torque offset (nv) or None
        if errors.torque_offset is not None and np.any(errors.torque_offset):
            self._offset = self._generalized_vector(errors.torque_offset, "torque_offset")
        self.controller = controller
        self.tau_max = effort_bounds(plant) if saturate else np.full(plant.n_act, NO_LIMIT)
        # windowed perturbations: (event, generalized force of a TorqueOffset (nv) or None)
        self._perturbations: list[tuple[TorqueOffset | ExternalWrench, np.ndarray | None]] = []
        self._frame_ids: dict[str, int] = {}
        self._clock = StepClock(self.dt)
        self.reset(plant.q_reference, np.zeros(plant.nv))

    # ------------------------------------------------------------------ Simulator
    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return self._clock.time

    def reset(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> None:
        """Set the state (q: nq, v: nv) at time ``t`` [s]; acceleration() is then the one at
        zero control."""
        q, v = self.plant.check_state(q, v)
        if t != self.time:
            self.actuators.clear()
        self._q, self._v = q.copy(), v.copy()
        self._clock.reset(t)
        self._tau = self.disturbance(self._q, self._v, self.time)
        self._qdd = self._aba(self._q, self._v, self._tau)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) now (arrays that later steps replace, never modify)."""
        return self._q, self._v

    def acceleration(self) -> np.ndarray:
        """qdd [rad/s^2] at the start state of the last step (its first RK stage)."""
        return self._qdd

    def applied_torque(self) -> np.ndarray:
        """tau_act + tau_int + tau_friction + J^T w_ext (nv) [Nm] at the start of the last step."""
        return self._tau

    def perturb(self, events: Iterable[Windowed]) -> None:
        """Apply these windowed events from now on (TorqueOffset: n_act entries; a Grab is a
        ConfigurationError: it needs MuJoCo)."""
        checked = check_perturbations(events, self.plant.n_act, "PinocchioSimulator.perturb")
        out: list[tuple[TorqueOffset | ExternalWrench, np.ndarray | None]] = []
        for e in checked:
            if isinstance(e, Grab):
                raise ConfigurationError(
                    f"PinocchioSimulator.perturb: Grab {e.name!r} needs the MuJoCo simulator "
                    "(simulator.type: mujoco)"
                )
            if isinstance(e, ExternalWrench):
                self._frame_ids[e.frame] = self.plant.frame_id(e.frame)
                out.append((e, None))
            else:
                tau = np.zeros(self.plant.nv)
                tau[self.plant.n_base :] = e.tau
                out.append((e, tau))
        self._perturbations = out

    def step(self, tau_act: np.ndarray) -> None:
        """Advance ``dt`` from the current state; ``tau_act`` [Nm] (n_act) is the torque at the
        start (and over the whole step without ``controller``, or with semi-implicit Euler)."""
        dt, m = self.dt, self.plant.model
        q, v, t = self._q, self._v, self.time
        if self.actuators.ideal:
            tau0 = self._generalized(tau_act)
            ctrl = self.controller
        else:  # the delayed, lagged command, held over the step
            self.actuators.period(self._generalized(tau_act, clip=False))
            tau0 = self._generalized(self.actuators.substep())
            ctrl = None
        self._tau = tau0 + self.disturbance(q, v, t)
        a0 = self._qdd = self._aba(q, v, self._tau)
        if self.integrator == "semi_implicit_euler":
            v1 = v + dt * a0
            self._q, self._v = pin.integrate(m, q, dt * v1), v1
            self._clock.tick()
            return

        def f(qq: np.ndarray, vv: np.ndarray, tt: float) -> tuple[np.ndarray, np.ndarray]:
            tau = tau0 if ctrl is None else self._generalized(ctrl(qq, vv, tt))
            return vv, self._aba(qq, vv, tau + self.disturbance(qq, vv, tt))

        k1 = (v, a0)
        q2 = pin.integrate(m, q, 0.5 * dt * k1[0])
        k2 = f(q2, v + 0.5 * dt * k1[1], t + 0.5 * dt)
        q3 = pin.integrate(m, q, 0.5 * dt * k2[0])
        k3 = f(q3, v + 0.5 * dt * k2[1], t + 0.5 * dt)
        q4 = pin.integrate(m, q, dt * k3[0])
        k4 = f(q4, v + dt * k3[1], t + dt)
        dq = (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]) / 6.0
        dv = (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]) / 6.0
        self._q, self._v = pin.integrate(m, q, dt * dq), v + dt * dv
        self._clock.tick()

    # ------------------------------------------------------------------ dynamics
    def disturbance(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        """tau_int + joint friction + J^T w_ext at (q, v, t) (generalized forces, nv)."""
        m, d = self.plant.model, self.plant.data
        tau = -self.viscous * v - self.coulomb * np.tanh(v / 0.01)
        if self._offset is not None:
            tau = tau + self._offset
        for e, offset in self._perturbations:
            if not active(e, t):
                continue
            if offset is not None:
                tau = tau + offset
            else:
                assert isinstance(e, ExternalWrench)
                pin.computeJointJacobians(m, d, q)
                pin.updateFramePlacements(m, d)
                J = pin.getFrameJacobian(m, d, self._frame_ids[e.frame], LWA)
                tau = tau + J.T @ e.wrench
        return tau

    def _generalized(self, tau_act: np.ndarray, clip: bool = True) -> np.ndarray:
        """Actuated joint torques (n_act) as generalized forces (nv; no base rows here),
        clipped to the effort limits unless ``clip`` is False."""
        tau = np.asarray(tau_act, dtype=float)
        if tau.shape != (self.plant.n_act,):
            raise StateError(
                f"PinocchioSimulator.step: tau_act must have n_act = {self.plant.n_act} entries, "
                f"got shape {tau.shape}"
            )
        return np.clip(tau, -self.tau_max, self.tau_max) if clip else tau

    def _generalized_vector(self, values: np.ndarray, what: str) -> np.ndarray:
        """An n_act vector of a plant error as generalized forces (nv, zero base rows)."""
        arr = np.asarray(values, dtype=float)
        if arr.shape != (self.plant.n_act,) or not np.isfinite(arr).all():
            raise ConfigurationError(
                f"PinocchioSimulator: {what} must be {self.plant.n_act} finite numbers "
                f"(robot.joint_names order), got shape {arr.shape}"
            )
        out = np.zeros(self.plant.nv)
        out[self.plant.n_base :] = arr
        return out

    def _friction(self, value: float | np.ndarray, what: str) -> float | np.ndarray:
        """A friction coefficient: a scalar for every joint, or per joint (n_act -> nv)."""
        if np.ndim(value) == 0:
            return float(value)  # type: ignore[arg-type]
        return self._generalized_vector(np.asarray(value), what)

    def _aba(self, q: np.ndarray, v: np.ndarray, tau_total: np.ndarray) -> np.ndarray:
        return pin.aba(self.plant.model, self.plant.data, q, v, tau_total).copy()
