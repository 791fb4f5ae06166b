"""Model error and contact uncertainty: talos-stand and talos-push for MPTC and ID.

Runs every scenario x controller x condition (nominal; plant 10 % heavier than the
controller's model; a softer ground) and prints a Markdown table of the metrics.

    python bench/robustness.py [--quick]
"""

from __future__ import annotations

import argparse
import sys
import time

from mptc.run import run

CONDITIONS = {
    "nominal": [],
    "plant +10 % mass": ["simulator.plant.mass_scale=1.1"],
    "soft ground (timeconst 0.03 s)": ["simulator.ground.timeconst=0.03"],
}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="shorter runs (stand 3 s, fewer pushes)")
    ap.add_argument(
        "--scenarios",
        default="talos-stand,talos-push",
        help="comma-separated, e.g. talos-walk,talos-walk-push",
    )
    args = ap.parse_args()
    rows = []
    for scenario in args.scenarios.split(","):
        for cond, overrides in CONDITIONS.items():
            extra = list(overrides)
            if args.quick:
                extra.append("duration=3.0" if scenario == "talos-stand" else "duration=2.0")
            for controller in ("mptc", "id"):
                t0 = time.perf_counter()
                m = run(
                    scenario, controller=controller, progress=False, plots=False, overrides=extra
                ).metrics
                rows.append((scenario, cond, controller, m, time.perf_counter() - t0))
                print(
                    f"{scenario:12s} {cond:32s} {controller:5s} done in {rows[-1][4]:.0f} s",
                    file=sys.stderr,
                )
    print(
        "| scenario | condition | controller | fell | max CoM error [mm] | max foot slip [mm] "
        "| contact force / weight | largest survived push [Ns] | steps | max foot error [mm] "
        "| max DCM error [mm] | QP failures | tick median [us] |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")

    def mm(x: float | None) -> str:
        return "-" if x is None else f"{1e3 * x:.1f}"

    for scenario, cond, controller, m, _ in rows:
        push = m.get("largest_survived_push_Ns")
        steps = f"{m['steps_completed']}/{m['steps_planned']}" if "steps_planned" in m else "-"
        print(
            f"| {scenario} | {cond} | {controller} | {m['fell']} | {mm(m['max_com_error_m'])} "
            f"| {mm(m['max_foot_slip_m'])} | {m['contact_force_sum_over_weight']:.3f} "
            f"| {'-' if push is None else f'{push:g}'} | {steps} "
            f"| {mm(m.get('max_foot_position_error_m'))} | {mm(m.get('max_dcm_error_m'))} "
            f"| {m['qp_failures']} | {m['controller_tick_median_us']:.0f} |"
        )
    print(
        f"\ncommand: python bench/robustness.py --scenarios {args.scenarios}"
        f"{' --quick' if args.quick else ''}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
