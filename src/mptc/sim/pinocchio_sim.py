"""Simulator 1: forward dynamics of eq. (3) on Pinocchio (ABA), fixed-base robots.

The plant is its own :class:`~mptc.model.RobotModel` (it may be a scaled copy of the
controller's model, :meth:`RobotModel.scaled`) and adds joint friction
tau_f = -viscous * v - coulomb * tanh(v / 0.01) to the commanded torque.

Integrators (step ``dt`` [s]):

* ``"rk4"`` (default) -- classic 4th-order Runge-Kutta of the closed loop, the controller
  evaluated at every stage, as in the paper's "forward integration of (3) that used the
  computed controller torques as input": continuous-time control, integration error O(dt^4).
* ``"semi_implicit_euler"`` -- v += dt qdd, q = integrate(q, dt v): a sampled controller with
  zero-order hold at 1/dt, like a real control loop.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

from mptc.errors import ConfigurationError
from mptc.model import LWA, RobotModel
from mptc.sim.events import ExternalWrench, TorqueOffset, active

INTEGRATORS = ("rk4", "semi_implicit_euler")

TorqueFn = Callable[[np.ndarray, np.ndarray, float], np.ndarray]


class PinocchioSimulator:
    """Integrates M qdd + C v + tau_g = tau_cmd + tau_int + tau_friction + J^T w_ext."""

    def __init__(
        self,
        plant: RobotModel,
        dt: float = 1e-3,
        integrator: str = "rk4",
        viscous_friction: float = 0.0,
        coulomb_friction: float = 0.0,
    ) -> None:
        if plant.floating_base:
            raise ConfigurationError(
                f"{plant.name} has a floating base; the Pinocchio simulator handles fixed-base "
                "robots only (use the MuJoCo backend for contacts)"
            )
        if integrator not in INTEGRATORS:
            raise ConfigurationError(f"unknown integrator {integrator!r}; use one of {INTEGRATORS}")
        if not dt > 0:
            raise ConfigurationError(f"simulator dt must be > 0 s, got {dt}")
        self.plant = plant
        self.dt = float(dt)
        self.integrator = integrator
        self.viscous = float(viscous_friction)
        self.coulomb = float(coulomb_friction)
        self.perturbations: list[TorqueOffset | ExternalWrench] = []
        self._frame_ids: dict[str, int] = {}

    def set_perturbations(self, events: list[TorqueOffset | ExternalWrench]) -> None:
        for e in events:
            if isinstance(e, ExternalWrench):
                self._frame_ids[e.frame] = self.plant.frame_id(e.frame)
        self.perturbations = list(events)

    def disturbance(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        """tau_int + joint friction + J^T w_ext at (q, v, t) (generalized forces)."""
        m, d = self.plant.model, self.plant.data
        tau = -self.viscous * v - self.coulomb * np.tanh(v / 0.01)
        for e in self.perturbations:
            if not active(e, t):
                continue
            if isinstance(e, TorqueOffset):
                tau = tau + e.tau
            else:
                fid = self._frame_ids[e.frame]
                pin.computeJointJacobians(m, d, q)
                pin.updateFramePlacements(m, d)
                J = pin.getFrameJacobian(m, d, fid, LWA)
                tau = tau + J.T @ e.wrench
        return tau

    def acceleration(self, q: np.ndarray, v: np.ndarray, tau_total: np.ndarray) -> np.ndarray:
        return pin.aba(self.plant.model, self.plant.data, q, v, tau_total).copy()

    def step(
        self, q: np.ndarray, v: np.ndarray, t: float, tau0: np.ndarray, torque: TorqueFn
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance one step from (q, v, t). ``tau0`` is the commanded torque at (q, v, t),
        ``torque(q, v, t)`` the controller for later RK stages. Returns (q+, v+, qdd0)."""
        dt, m = self.dt, self.plant.model
        a0 = self.acceleration(q, v, tau0 + self.disturbance(q, v, t))
        if self.integrator == "semi_implicit_euler":
            v1 = v + dt * a0
            return pin.integrate(m, q, dt * v1), v1, a0

        def f(dq_v: tuple[np.ndarray, np.ndarray], tt: float) -> tuple[np.ndarray, np.ndarray]:
            qq, vv = dq_v
            return vv, self.acceleration(qq, vv, torque(qq, vv, tt) + self.disturbance(qq, vv, tt))

        k1 = (v, a0)
        q2 = pin.integrate(m, q, 0.5 * dt * k1[0])
        k2 = f((q2, v + 0.5 * dt * k1[1]), t + 0.5 * dt)
        q3 = pin.integrate(m, q, 0.5 * dt * k2[0])
        k3 = f((q3, v + 0.5 * dt * k2[1]), t + 0.5 * dt)
        q4 = pin.integrate(m, q, dt * k3[0])
        k4 = f((q4, v + dt * k3[1]), t + dt)
        dq = (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]) / 6.0
        dv = (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]) / 6.0
        return pin.integrate(m, q, dt * dq), v + dt * dv, a0
