"""One trial of a campaign: the base scenario with the trial's edits, simulated, as one row.

A row holds the trial's id, variant, index and perturbation values (``p:<key>``), every
scalar of the run's ``metrics.json`` except timings (``m:<key>``: deterministic, so a replay
reproduces the row exactly), and what the campaign adds:

* ``survived`` -- neither fell nor diverged; ``t_fail_s`` the time of the fall or
  divergence (NaN when it survived);
* ``rms:<task>``, ``max:<task>`` -- the RMS and the maximum over time of each scenario task's
  error norm (its rows of the log's ``task_error_rows``, at any granularity; units of the
  task: m, rad, ...);
* ``torque_hf_ms_Nm2`` -- the high-frequency torque power: the mean square of the commanded
  joint torques above ``hf_cutoff_hz`` (Parseval on each joint's spectrum, summed over
  joints) [Nm^2], the vibration a passive controller should not excite.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mptc.sweep.campaign import LoadedCampaign, Variant

#: metrics that measure the machine, not the run (kept out of rows: a replay must match)
_TIMING = ("tick", "wall", "realtime", "compiled_kernel")


def high_frequency_power(x: np.ndarray, dt: float, cutoff_hz: float) -> float:
    """Mean square [x^2] of the part of each column of ``x`` (samples every ``dt`` [s]) above
    ``cutoff_hz``, summed over columns (Parseval: one-sided spectrum, DC excluded)."""
    n = x.shape[0]
    if n < 4:
        return 0.0
    X = np.fft.rfft(x - x.mean(axis=0), axis=0)
    f = np.fft.rfftfreq(n, dt)
    w = np.where((f > 0) & (f < 0.5 / dt), 2.0, 1.0)  # one-sided weights (Nyquist once)
    sel = f > cutoff_hz
    return float((w[sel, None] * np.abs(X[sel]) ** 2).sum() / n**2)


def run_trial(lc: LoadedCampaign, variant: Variant, index: int) -> dict[str, Any]:
    """Simulate trial ``index`` of ``variant`` and return its row (module docstring)."""
    from mptc.run import run

    values = lc.sample(index)
    res = run(
        lc.scenario_file,
        controller=variant.controller,
        progress=False,
        plots=False,
        overrides=lc.overrides(variant, values),
    )
    m, log = res.metrics, res.log
    row: dict[str, Any] = {
        "id": f"{variant.name}-{index:05d}",
        "variant": variant.name,
        "controller": res.controller,
        "index": index,
    }
    row.update({f"p:{k}": v for k, v in values.items()})
    for k, v in m.items():
        if any(s in k for s in _TIMING):
            continue
        if isinstance(v, bool | int | float) or v is None:
            row[f"m:{k}"] = v
    diverged = math.isfinite(float(log["diverged_at_s"])) if "diverged_at_s" in log else False
    fell = bool(m.get("fell", False))
    t = log["t"]
    row["survived"] = not (fell or diverged)
    row["t_fail_s"] = float(t[-1]) if (fell or diverged) and len(t) else math.nan
    # per scenario task, whatever the granularity (FC-PTC merges tasks, FD-PTC splits them)
    owners, rows = log["task_row_owner"], log["task_error_rows"]
    for name in dict.fromkeys(owners.tolist()):
        err = np.sqrt((rows[:, owners == name] ** 2).sum(axis=1))
        row[f"rms:{name}"] = float(np.sqrt((err**2).mean())) if len(err) else math.nan
        row[f"max:{name}"] = float(err.max()) if len(err) else math.nan
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    row["torque_hf_ms_Nm2"] = high_frequency_power(log["tau_cmd"], dt, lc.spec.hf_cutoff_hz)
    return row
