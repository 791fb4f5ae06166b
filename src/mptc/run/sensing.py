"""Sensor noise: the state the controller sees is the true one plus seeded Gaussian noise
(``simulator.sensor_noise``); the simulator integrates the true state and the logs record it.

Position noise is a tangent-space displacement ``dq`` applied with ``pin.integrate`` (so a
continuous joint's (cos, sin) pair and the base quaternion stay valid): ``dq`` holds N(0, q^2)
per joint dof, N(0, base_position^2) per base translation axis and N(0, base_orientation^2)
per rotation-vector axis (base frame; the noise is isotropic, so the frame does not matter);
velocity noise adds N(0, v^2) per joint velocity, N(0, base_velocity^2) and
N(0, base_angular_velocity^2) per base axis. One sample per control tick, held over it.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from mptc.model import RobotModel
from mptc.scenarios.spec import SensorNoiseSettings


class SensorNoise:
    """Seeded noise of one run (a fresh instance per run gives the same samples)."""

    def __init__(self, model: RobotModel, spec: SensorNoiseSettings) -> None:
        self.model = model
        self.rng = np.random.default_rng(spec.seed)
        nb, nv = model.n_base, model.nv
        self.q_std = np.full(nv, float(spec.q))
        self.v_std = np.full(nv, float(spec.v))
        if nb:
            self.q_std[:3], self.q_std[3:6] = spec.base_position, spec.base_orientation
            self.v_std[:3], self.v_std[3:6] = spec.base_velocity, spec.base_angular_velocity
        self._dq = np.zeros(nv)
        self._dv = np.zeros(nv)

    @property
    def active(self) -> bool:
        return bool(self.q_std.any() or self.v_std.any())

    def sample(self) -> None:
        """Draw this tick's noise."""
        self._dq = self.rng.standard_normal(self.model.nv) * self.q_std
        self._dv = self.rng.standard_normal(self.model.nv) * self.v_std

    def sensed(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) as the sensors report them, with this tick's noise."""
        return pin.integrate(self.model.model, q, self._dq), v + self._dv


__all__ = ["SensorNoise"]
