"""`mptc check` against outcomes: does its closed-loop verdict predict which runs diverge?

For every scenario given (default: every built-in) and each variant -- ``nominal``,
``damping-x10`` (every task's D, damping_ratio and ID kd times ten) and ``dt-x2`` (the control
period and simulator step doubled) -- and each controller (mptc, id), this script builds the
run as ``mptc run`` does, asks :func:`mptc.loop_stability.loop_stability` (the verdict of
``mptc check``) and the per-task estimate of :mod:`mptc.gains` (the older verdict), then
for a walk also the verdict in its first single-support phase
(:func:`~mptc.loop_stability.single_support_stability`; ``mptc check`` calls a run unstable
when either is), then simulates ``--duration`` s (default: the scenario's, at most 10 s) with no events and records
the outcome: ``diverged`` (``diverged_at_s``), ``fell`` (stopped early), ``vibrating`` (an
unstable mode the torque limits bound: the joint velocities ring from tick to tick, RMS of
their second difference beyond :data:`RINGING` in most windows of the run after
:data:`LATE_S`, :func:`windowed_ringing`: a touchdown's impact rings in one or two windows and
does not count) or ``stable``; the first three are what an "unstable" verdict predicts. It prints a table of predicted against actual
and the wrong predictions, and writes both to ``--out`` (JSON with the commit and versions).

    python bench/check_outcomes.py                          # all built-ins, ~10-20 min
    python bench/check_outcomes.py --scenarios talos-stand,g1-stand --duration 3
    python bench/check_outcomes.py --extra my_robot.yaml    # user scenario files too
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from mptc.gains import scenario_stability
from mptc.loop_stability import (
    RING_WINDOW_S,
    RINGING,
    loop_stability,
    single_support_stability,
    velocity_ringing,
)
from mptc.run.loop import simulate
from mptc.scenarios import loader

VARIANTS = ("nominal", "damping-x10", "dt-x2")
#: [s] outcomes look at the run from here on (the initial transient: contacts closing)
LATE_S = 0.5


def ringing_windows(
    model: Any,
    t: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
    start: float = LATE_S,
    window_s: float = RING_WINDOW_S,
) -> np.ndarray:
    """[rad/s] :func:`~mptc.loop_stability.velocity_ringing` of each consecutive window of
    ``window_s`` of the logged run (t: rows, q: rows x nq, v: rows x nv) from ``start`` on
    (a run shorter than one window there: one window of what there is; none: empty)."""
    late = np.flatnonzero(np.asarray(t) >= start)
    if late.size < 3:
        return np.zeros(0)
    dt_log = float(np.median(np.diff(t))) if len(t) > 1 else float("inf")
    w = max(3, int(round(window_s / dt_log)))
    starts = range(0, max(1, late.size - w + 1), w)
    return np.array(
        [velocity_ringing(model, q[late[i : i + w]], v[late[i : i + w]]) for i in starts]
    )


def windowed_ringing(
    model: Any, t: np.ndarray, q: np.ndarray, v: np.ndarray, start: float = LATE_S
) -> tuple[float | None, float | None]:
    """[rad/s] (median, worst) of :func:`ringing_windows`: a loop that vibrates rings in most
    windows, a touchdown's impact (or any short transient) in one or two, which the median
    passes over (the RMS over the whole run counted it). (None, None): < 3 rows after start."""
    rings = ringing_windows(model, t, q, v, start)
    if not rings.size:
        return None, None
    return float(np.median(rings)), float(rings.max())


def is_vibrating(median_ringing: float | None) -> bool:
    """The ``vibrating`` outcome: the median window rings beyond :data:`RINGING`."""
    return median_ringing is not None and median_ringing > RINGING


def _scale(g: Any, f: float) -> Any:
    if g is None:
        return None
    if isinstance(g, (list, tuple)):
        return [_scale(x, f) for x in g]
    return float(g) * f


def variant(name_or_path: str, kind: str, duration: float | None) -> tuple[Any, str]:
    """The scenario of one variant (loaded and edited as ``mptc run --set`` would)."""
    sets = [] if duration is None else [f"duration={duration}"]
    sc, file = loader.load(name_or_path, sets)
    sets += ["events=[]", "push_test=null", "decoupling_checks=[]"]
    if kind == "dt-x2":
        sets.append(f"simulator.dt={2 * sc.simulator.dt}")
    sc, file = loader.load(name_or_path, sets)
    if kind == "damping-x10":
        for task in sc.tasks:
            for key in ("D", "damping_ratio"):
                if getattr(task, key, None) is not None:
                    setattr(task, key, _scale(getattr(task, key), 10.0))
            ig = getattr(task, "id_gains", None)
            if ig is not None and getattr(ig, "kd", None) is not None:
                ig.kd = _scale(ig.kd, 10.0)
    return sc, file


def one(name: str, kind: str, controller: str, duration: float | None) -> dict[str, Any]:
    row: dict[str, Any] = {"scenario": name, "variant": kind, "controller": controller}
    try:
        sc, file = variant(name, kind, duration)
        built = loader.build(sc, file, controller)
    except Exception as exc:  # a variant that cannot be built (e.g. a walk's timing at 2 dt)
        row["error"] = f"{type(exc).__name__}: {exc}"
        return row
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        per_task = scenario_stability(built)
        t0 = time.perf_counter()
        ls = loop_stability(built)
        ss = single_support_stability(built)  # a walk: also in its first single support
        row["check_s"] = time.perf_counter() - t0
        log = simulate(built, progress=False)
    row["per_task_unstable"] = any(r.warning is not None for r in per_task)
    row["double_support_unstable"] = bool(ls.unstable)
    row["single_support_unstable"] = None if ss is None else bool(ss[1].unstable)
    if ss is not None:
        rate = ss[1].growth_rate
        row["single_support_growth_rate"] = rate if math.isfinite(rate) else None
        row["single_support_t_s"] = ss[0].t
    # mptc check's verdict: unstable in either support phase it looks at
    row["predicted_unstable"] = bool(ls.unstable) or bool(row["single_support_unstable"])
    row["growth_rate"] = None if not math.isfinite(ls.growth_rate) else ls.growth_rate
    row["confirmed_growth"] = ls.confirmed_growth
    row["note"] = ls.note
    d = float(log["diverged_at_s"])
    row["diverged_at_s"] = None if math.isnan(d) else d
    row["simulated_s"] = float(log["t"][-1]) if len(log["t"]) else 0.0
    # a run that stopped early without diverging has fallen (the loop's fall check)
    row["fell"] = (
        row["diverged_at_s"] is None and row["simulated_s"] < sc.duration - 2 * built.simulator.dt
    )
    row["diverged"] = row["diverged_at_s"] is not None or row["fell"]
    # a loop whose unstable mode the torque limits bound vibrates instead of diverging: the
    # largest joint speed over its velocity limit (> 1 after the first 0.5 s: vibrating)
    model = built.model
    lim = np.asarray(model.velocity_limit, float)
    ok = np.isfinite(lim) & (lim > 0) & (lim < 1e10)
    v = np.asarray(log["v"])[:, model.n_base :]
    late = np.asarray(log["t"]) >= LATE_S
    over = np.abs(v[late][:, ok]) / lim[ok] if late.any() and ok.any() else np.zeros((0, 0))
    row["max_speed_over_limit"] = float(over.max()) if over.size else None
    # ... and its velocity rings from tick to tick: the RMS of the second difference of the
    # logged joint velocities [rad/s] (smooth motion: ~ qddd dt^2, ~1e-6 here), the median
    # over windows after LATE_S (a touchdown's impact is not a vibration), and the worst window
    row["velocity_ringing"], row["velocity_ringing_worst_window"] = windowed_ringing(
        model, np.asarray(log["t"]), np.asarray(log["q"]), np.asarray(log["v"])
    )
    row["vibrating"] = is_vibrating(row["velocity_ringing"])
    row["outcome"] = (
        "diverged" if row["diverged_at_s"] is not None
        else "fell" if row["fell"]
        else "vibrating" if row["vibrating"]
        else "stable"
    )  # fmt: skip
    row["unstable_outcome"] = row["outcome"] != "stable"
    return row


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--scenarios", help="comma-separated names (default: every built-in)")
    ap.add_argument("--extra", nargs="*", default=[], help="scenario files to add")
    ap.add_argument("--controllers", default="mptc,id")
    ap.add_argument("--variants", default=",".join(VARIANTS))
    ap.add_argument(
        "--duration", type=float, default=None, help="[s] default: the file's, at most 10"
    )
    ap.add_argument("--out", default="bench/results/check_outcomes.json")
    args = ap.parse_args()
    names = args.scenarios.split(",") if args.scenarios else loader.builtin_names()
    names = list(names) + list(args.extra)
    rows = []
    for name in names:
        dur = args.duration
        if dur is None:
            sc, _ = loader.load(name)
            dur = 10.0 if sc.duration is None else min(sc.duration, 10.0)  # a walk: its own
        for kind in args.variants.split(","):
            for ctrl in args.controllers.split(","):
                r = one(name, kind, ctrl, dur)
                rows.append(r)
                print(json.dumps(r), flush=True)
    scored = [r for r in rows if "error" not in r]
    wrong = [r for r in scored if r["predicted_unstable"] != r["unstable_outcome"]]
    wrong_old = [r for r in scored if r["per_task_unstable"] != r["unstable_outcome"]]
    print(
        f"\n{len(scored)} runs ({len(rows) - len(scored)} variants not buildable); "
        f"closed-loop verdict wrong in {len(wrong)}, per-task verdict wrong in {len(wrong_old)}"
    )
    for r in wrong:
        print("  WRONG:", r)
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], capture_output=True, text=True
        ).stdout.strip()
    except OSError:
        commit = ""
    import mujoco
    import pinocchio

    import mptc

    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({
        "commit": commit, "mptc": mptc.__version__, "pinocchio": pinocchio.__version__,
        "mujoco": mujoco.__version__, "numpy": np.__version__, "argv": sys.argv[1:],
        "rows": rows, "wrong": len(wrong), "wrong_per_task": len(wrong_old),
    }, indent=1))  # fmt: skip
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
