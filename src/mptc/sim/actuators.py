"""Actuator dynamics between the controller's command and the torque that acts on the plant:
a transport delay and a first-order lag (motor bandwidth), the same in every simulator.

Per control period ``dt`` the simulator calls :meth:`Actuators.period` with the new command
and then, per integration substep of ``h = dt / n_substeps``, :meth:`Actuators.substep`:

* delay ``d = (n + f) dt`` (n whole periods, 0 <= f < 1): the period's input is the command
  of ``d`` seconds ago, linearly interpolated between the two bracketing commands,
  ``u_k = (1 - f) tau_cmd[k - n] + f tau_cmd[k - n - 1]`` (:func:`delayed_command`);
* lag of bandwidth ``f_c`` [Hz]: ``tau += (1 - exp(-2 pi f_c h)) (u_k - tau)`` per substep
  (:func:`lag_step`), the exact discretisation of ``dtau/dt = 2 pi f_c (u - tau)`` with u held.

Before the first command the actuators hold it (no start-up transient). Saturation and torque
offsets act after these (in the simulators).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from mptc.reals import ACTUATOR_BANDWIDTH, TIME_STEP, TORQUE_DELAY


def delayed_command(history: deque[np.ndarray], n: int, f: float) -> np.ndarray:
    """u_k = (1 - f) tau_cmd[k - n] + f tau_cmd[k - n - 1] of a delay (n + f) dt;
    ``history[i]`` is the command of i periods ago."""
    if f == 0.0:
        return history[n]
    return (1.0 - f) * history[n] + f * history[n + 1]


def lag_step(tau: np.ndarray, u: np.ndarray, alpha: float) -> np.ndarray:
    """One substep of the first-order lag: tau + alpha (u - tau), alpha = 1 - exp(-2 pi f_c h)."""
    return tau + alpha * (u - tau)


class Actuators:
    """Delay and first-order lag of the n_act joint torques (see the module doc).

    ``delay`` [s] in :data:`~mptc.reals.TORQUE_DELAY` (0 to 1 s); ``bandwidth`` [Hz] > 0 or
    None (no lag); ``dt`` the control period [s] and ``n_substeps`` the integration steps per
    period (the lag's step h = dt / n_substeps). The ranges are those of the scenario keys
    ``simulator.plant.torque_delay`` / ``actuator_bandwidth`` (:mod:`mptc.reals`): a
    ConfigurationError outside them.
    """

    def __init__(
        self, dt: float, n_substeps: int = 1, delay: float = 0.0, bandwidth: float | None = None
    ) -> None:
        dt = TIME_STEP.check(dt, "Actuators: the control period dt")
        delay = TORQUE_DELAY.check(delay, "torque_delay")
        if bandwidth is not None:
            bandwidth = ACTUATOR_BANDWIDTH.check(bandwidth, "actuator_bandwidth (or None)")
        self.delay, self.bandwidth = delay, bandwidth
        ratio = delay / dt
        if abs(ratio - round(ratio)) < 1e-9:  # whole periods: no interpolation round-off
            ratio = float(round(ratio))
        self.n = int(math.floor(ratio))
        self.f = ratio - self.n
        h = dt / n_substeps
        self.alpha = None if bandwidth is None else 1.0 - math.exp(-2.0 * math.pi * bandwidth * h)
        self._history: deque[np.ndarray] = deque(maxlen=self.n + 2)
        self._u: np.ndarray | None = None
        self._tau: np.ndarray | None = None

    @property
    def ideal(self) -> bool:
        """No delay and no lag: the applied torque is the command."""
        return self.delay == 0.0 and self.alpha is None

    def clear(self) -> None:
        """Forget the past commands and the lag state (a new run)."""
        self._history.clear()
        self._u = self._tau = None

    def period(self, tau_cmd: np.ndarray) -> np.ndarray:
        """Record the command of a new control period; returns its delayed command u_k."""
        cmd = np.array(tau_cmd, dtype=float)
        if not self._history:
            self._history.extend([cmd] * self._history.maxlen)  # type: ignore[operator]
        else:
            self._history.appendleft(cmd)
        self._u = delayed_command(self._history, self.n, self.f)
        return self._u

    def substep(self) -> np.ndarray:
        """The torque over the next substep (after :meth:`period`): the lagged u_k."""
        assert self._u is not None, "Actuators.period must come first"
        if self.alpha is None:
            return self._u
        self._tau = (
            self._u.copy() if self._tau is None else lag_step(self._tau, self._u, self.alpha)
        )
        return self._tau


__all__ = ["Actuators", "delayed_command", "lag_step"]
