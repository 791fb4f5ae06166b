"""Model error and contact uncertainty: talos-stand and talos-push for MPTC and ID.

Runs every scenario x controller x condition (nominal; plant 10 % heavier than the
controller's model; a softer ground) and prints a Markdown table of the metrics.

    python bench/robustness.py [--quick]
"""

from __future__ import annotations

import argparse
import sys
import time

from mptc import runner

CONDITIONS = {
    "nominal": [],
    "plant +10 % mass": ["simulator.plant.mass_scale=1.1"],
    "soft ground (timeconst 0.03 s)": ["simulator.ground.timeconst=0.03"],
}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="shorter runs (stand 3 s, fewer pushes)")
    args = ap.parse_args()
    rows = []
    for scenario in ("talos-stand", "talos-push"):
        for cond, overrides in CONDITIONS.items():
            extra = list(overrides)
            if args.quick:
                extra.append("duration=3.0" if scenario == "talos-stand" else "duration=2.0")
            for controller in ("mptc", "id"):
                t0 = time.perf_counter()
                m = runner.run(scenario, controller=controller, progress=False, plots=False,
                               overrides=extra).metrics
                rows.append((scenario, cond, controller, m, time.perf_counter() - t0))
                print(f"{scenario:12s} {cond:32s} {controller:5s} done in {rows[-1][4]:.0f} s",
                      file=sys.stderr)
    print("| scenario | condition | controller | fell | max CoM error [mm] | max foot slip [mm] "
          "| contact force / weight | largest survived push [Ns] | QP failures | tick median [us] |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for scenario, cond, controller, m, _ in rows:
        push = m.get("largest_survived_push_Ns")
        print(f"| {scenario} | {cond} | {controller} | {m['fell']} | {1e3 * m['max_com_error_m']:.1f} "
              f"| {1e3 * m['max_foot_slip_m']:.2f} | {m['contact_force_sum_over_weight']:.3f} "
              f"| {'-' if push is None else f'{push:g}'} | {m['qp_failures']} "
              f"| {m['controller_tick_median_us']:.0f} |")
    print(f"\ncommand: python bench/robustness.py{' --quick' if args.quick else ''}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
