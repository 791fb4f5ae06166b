"""Shared pieces of the bench scripts: a machine-speed gauge and the timing summary."""

from __future__ import annotations

import time

import numpy as np


def calibration_ms() -> float:
    """A fixed pure-Python loop [ms] (best of 5): shows how fast the machine is right now."""
    best = float("inf")
    for _ in range(5):
        t0 = time.perf_counter()
        s = 0
        for i in range(200_000):
            s += i
        best = min(best, time.perf_counter() - t0)
    return best * 1e3


def summary(samples: list[np.ndarray], medians: list[float]) -> dict[str, float]:
    """Median, p90 and mean over all rounds' samples [us], and the best round's median."""
    all_ = np.concatenate(samples)
    return {
        "median": float(np.median(all_)),
        "p90": float(np.percentile(all_, 90)),
        "mean": float(all_.mean()),
        "best_round_median": min(medians),
    }
