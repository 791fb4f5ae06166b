"""Trials per minute of `mptc sweep` with 1 and 2 local workers and on a Dask LocalCluster.

Runs one small campaign (talos-stand, --duration seconds, --trials per variant, MPTC and ID)
three ways into fresh folders and prints trials/min of each and the 2-worker speed-up
(target >= 1.8x on 2 cores). Every run must finish every trial (checked).

    python bench/sweep_speed.py [--trials 6] [--duration 1.0]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from mptc.sweep import run_campaign
from mptc.sweep.store import TrialStore

CAMPAIGN = """name: speed
scenario: talos-stand
duration: {duration}
trials: {trials}
seed: 1
variants:
  - {{name: mptc, controller: mptc}}
  - {{name: id, controller: id}}
perturbations:
  simulator.plant.mass_scale: {{uniform: [1.0, 1.2]}}
"""


def _timed(path: Path, out: Path, **kw: object) -> float:
    t0 = time.perf_counter()
    _, ran = run_campaign(str(path), out, progress=False, **kw)  # type: ignore[arg-type]
    dt = time.perf_counter() - t0
    assert ran == len(TrialStore(out).done()), "every trial must finish"
    return ran / dt * 60.0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--trials", type=int, default=6, help="trials per variant")
    ap.add_argument("--duration", type=float, default=1.0, help="simulated seconds per trial")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "speed.yaml"
        path.write_text(CAMPAIGN.format(duration=args.duration, trials=args.trials))
        one = _timed(path, Path(d) / "w1", workers=1)
        two = _timed(path, Path(d) / "w2", workers=2)
        from distributed import LocalCluster

        with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as c:
            dask = _timed(path, Path(d) / "dask", scheduler=c.scheduler_address)
    n = 2 * args.trials
    print(f"campaign: talos-stand {args.duration} s, {n} trials (MPTC and ID)")
    print(f"local, 1 worker:    {one:6.1f} trials/min")
    print(f"local, 2 workers:   {two:6.1f} trials/min  ({two / one:.2f}x of 1 worker)")
    print(f"Dask LocalCluster (2 workers): {dask:6.1f} trials/min  ({dask / one:.2f}x)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
