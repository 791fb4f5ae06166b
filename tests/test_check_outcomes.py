"""bench/check_outcomes.py's ``vibrating`` outcome on synthetic joint-velocity logs: a loop
that rings at the sampling rate vibrates, a touchdown's impact transient does not (the
RMS over the whole run after 0.5 s counted it: a walk's touchdowns made it "vibrating")."""

from __future__ import annotations

import numpy as np
import pytest

from _helpers import load_bench
from mptc import robots
from mptc.loop_stability import RINGING, velocity_ringing

co = load_bench("check_outcomes")


def _log(dt: float = 1e-3, duration: float = 5.0):
    """(model, t, q, v) of panda holding its reference posture with a slow smooth motion."""
    model = robots.load("panda")
    t = np.arange(int(round(duration / dt)) + 1) * dt
    q = np.tile(model.q_reference, (len(t), 1))
    v = 0.1 * np.sin(2 * np.pi * 0.5 * t)[:, None] * np.ones(model.nv)
    return model, t, q, v


def _touchdowns(t: np.ndarray, every: float = 0.72, amplitude: float = 0.5) -> np.ndarray:
    """An impact at each touchdown: 20 ms of sampling-rate ringing, decaying (rad/s)."""
    out = np.zeros_like(t)
    for t0 in np.arange(0.6, t[-1], every):
        after = (t >= t0) & (t < t0 + 0.02)
        k = np.arange(after.sum())
        out[after] = amplitude * (-1.0) ** k * np.exp(-k / 5.0)
    return out


def _ringing_from(t: np.ndarray, t0: float, amplitude: float = 5e-3) -> np.ndarray:
    """A mode at the sampling rate bounded at ``amplitude`` (rad/s) from ``t0`` on."""
    return np.where(t >= t0, amplitude * (-1.0) ** np.arange(len(t)), 0.0)


@pytest.mark.parametrize("dt", [1e-3, 2e-3])
def test_smooth_motion_is_stable(dt: float) -> None:
    model, t, q, v = _log(dt)
    median, worst = co.windowed_ringing(model, t, q, v)
    assert median is not None and worst is not None
    assert median <= worst < RINGING
    assert not co.is_vibrating(median)


@pytest.mark.parametrize("dt", [1e-3, 2e-3])
def test_touchdown_transients_are_not_a_vibration(dt: float) -> None:
    model, t, q, v = _log(dt)
    v = v + _touchdowns(t)[:, None]
    late = t >= co.LATE_S
    assert velocity_ringing(model, q[late], v[late]) > RINGING  # what used to count
    median, worst = co.windowed_ringing(model, t, q, v)
    assert worst is not None and worst > RINGING  # the impacts are seen, in a few windows
    assert not co.is_vibrating(median)


@pytest.mark.parametrize("t0", [0.0, 2.0])
def test_a_loop_that_rings_for_most_of_the_run_vibrates(t0: float) -> None:
    """From the start or from 2 s of a 5 s run (with touchdowns on top): most windows ring."""
    model, t, q, v = _log()
    v = v + (_ringing_from(t, t0) + _touchdowns(t))[:, None]
    median, _ = co.windowed_ringing(model, t, q, v)
    assert co.is_vibrating(median)


def test_a_short_or_early_log_has_no_ringing() -> None:
    model, t, q, v = _log(duration=0.3)
    assert co.windowed_ringing(model, t, q, v) == (None, None)
    assert not co.is_vibrating(None)
    # shorter than a window after LATE_S: one window of what there is
    model, t, q, v = _log(duration=0.55)
    rings = co.ringing_windows(model, t, q, v + _ringing_from(t, 0.0)[:, None])
    assert rings.shape == (1,) and rings[0] > RINGING
