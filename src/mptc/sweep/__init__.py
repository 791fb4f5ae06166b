"""Robustness campaigns: ``mptc sweep CAMPAIGN`` runs many perturbed trials of a scenario for
several controllers, in parallel, and reports survival with confidence intervals.

* :mod:`mptc.sweep.campaign` -- the campaign file and how trial values are drawn;
* :mod:`mptc.sweep.trial` -- one trial, one row;
* :mod:`mptc.sweep.store` -- trial files (resume) and the Parquet table;
* :mod:`mptc.sweep.engines` -- local processes or a Dask cluster;
* :mod:`mptc.sweep.report` -- Wilson intervals, ``report.md`` and plots.
"""

from __future__ import annotations

import functools
import sys
import time
from pathlib import Path
from typing import Any

from mptc.extras import needs
from mptc.sweep.campaign import LoadedCampaign, load_campaign
from mptc.sweep.engines import DaskEngine, LocalEngine
from mptc.sweep.report import write_report
from mptc.sweep.store import TrialStore
from mptc.sweep.trial import run_trial

with needs("sweep"):
    from tqdm import tqdm


@functools.lru_cache(maxsize=4)
def _campaign(path: str) -> LoadedCampaign:
    return load_campaign(path)  # once per worker process


def trial_job(path: str, trial_id: str) -> dict[str, Any]:
    """What a worker runs: trial ``trial_id`` of the campaign file ``path``."""
    lc = _campaign(path)
    variant, index = lc.parse_id(trial_id)
    return run_trial(lc, variant, index)


def run_campaign(
    name_or_path: str,
    out: str | Path | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    limit: int | None = None,
    progress: bool = True,
) -> tuple[Path, int]:
    """Run the campaign's missing trials (resume), then write ``results.parquet`` and the
    report into ``out`` (default ``runs/sweep-<name>``). ``limit``: at most that many new
    trials this time. Returns (out, trials run now). Ctrl-C stops after the running trials
    are abandoned; finished ones are kept and the next call resumes."""
    lc = load_campaign(name_or_path)  # every key checked before any trial runs
    dest = Path(out) if out is not None else Path("runs") / f"sweep-{lc.name}"
    store = TrialStore(dest)
    todo = [i for i in lc.trial_ids() if i not in store.done()]
    if limit is not None:
        todo = todo[:limit]
    engine = DaskEngine(scheduler) if scheduler else LocalEngine(workers)
    ran = 0
    t0 = time.perf_counter()
    futures = [engine.submit(trial_job, lc.file, tid) for tid in todo]
    bar = tqdm(total=len(todo), desc=f"{lc.name} ({engine.name}, {engine.workers} workers)",
               unit="trial", disable=not progress)  # fmt: skip
    try:
        for fut in engine.as_completed(futures):
            store.save(fut.result())
            ran += 1
            bar.update(1)
    except KeyboardInterrupt:
        engine.cancel(futures)
        print(f"\ninterrupted: {ran} trials finished now, {len(store.done())} in all; run the "
              "same command again to resume", file=sys.stderr)  # fmt: skip
        raise
    finally:
        bar.close()
        engine.close()
    rate = ran / max(time.perf_counter() - t0, 1e-9) * 60.0
    if progress and ran:
        print(f"{ran} trials in {time.perf_counter() - t0:.1f} s ({rate:.1f} trials/min)")
    rows = store.rows()
    if rows:
        store.write_parquet()
        write_report(lc, rows, dest)
    return dest, ran


def replay(name_or_path: str, trial_id: str, out: str | Path | None = None) -> dict[str, Any]:
    """Rerun one trial from its id; ``{"row": new row, "stored": stored row or None,
    "identical": bool | None, "differences": {key: (stored, new)}}``."""
    lc = load_campaign(name_or_path)
    variant, index = lc.parse_id(trial_id)
    row = run_trial(lc, variant, index)
    dest = Path(out) if out is not None else Path("runs") / f"sweep-{lc.name}"
    stored = TrialStore(dest).load(trial_id) if dest.is_dir() else None
    diffs: dict[str, tuple[Any, Any]] = {}
    if stored is not None:
        for k in sorted(set(row) | set(stored)):
            a, b = stored.get(k), row.get(k)
            same = a == b or (isinstance(a, float) and isinstance(b, float) and a != a and b != b)
            if not same:
                diffs[k] = (a, b)
    return {"row": row, "stored": stored, "identical": None if stored is None else not diffs,
            "differences": diffs}  # fmt: skip


__all__ = ["load_campaign", "run_campaign", "replay", "trial_job"]
