"""The README's table of the model-error campaigns that have run (issue 18), from their stored
rows alone.

Every folder under ``bench/results/model_errors/`` is a campaign folder as ``mptc sweep``
writes it (``campaign.json``, ``results.parquet``, ``fingerprint.json``, ``report.md``). Per
campaign, one row: the trials both variants finished, each variant's survival with its 95 %
Wilson interval, the discordant pairs, the paired difference of survival (MPTC - ID) with its
95 % Newcombe interval and the exact McNemar p (:func:`mptc.sweep.report.paired_comparison`,
the numbers of its report.md), and the Holm-corrected p over all the campaigns of the table
(one family: the same question, MPTC against ID, asked once per error type); on the trials
both survived, the medians of the max CoM error and of the high-frequency torque power with
the Wilcoxon signed-rank p (exploratory: no correction).

    python bench/model_errors_table.py            # prints the Markdown table

tests/test_sweep_results.py checks that the README holds exactly this table and that every
stored report.md is what ``mptc sweep report`` makes from the stored rows.
"""

from __future__ import annotations

import sys
from pathlib import Path

from mptc.sweep.report import load_folder, paired_comparison, paired_metrics
from mptc.sweep.stats import holm, wilson

#: the stored campaign folders
RESULTS = Path(__file__).resolve().parent / "results" / "model_errors"
#: the lines around the table in the README
BEGIN, END = "<!-- model-errors-table begin -->", "<!-- model-errors-table end -->"


def _rate(k: int, n: int) -> str:
    lo, hi = wilson(k, n)
    return f"{k}/{n} [{lo:.2f}, {hi:.2f}]"


def _metric(metrics: dict, key: str, scale: float) -> str:
    """Median on the pairs both survived, MPTC / ID, and the Wilcoxon p (exploratory)."""
    e = metrics.get(key)
    if e is None or e.get("median_reference") is None:
        return "-"
    a, b = scale * e["median_reference"], scale * e["median_variant"]
    return f"{a:.3g} / {b:.3g} ({e['p_value']:.2g})"


def rows(results: Path = RESULTS) -> list[dict]:
    """One entry per stored campaign folder: its name, commit and paired comparison."""
    out = []
    for folder in sorted(p for p in results.iterdir() if (p / "results.parquet").is_file()):
        lc, stored = load_folder(folder)
        (cmp,) = paired_comparison(lc, stored)  # the campaigns have two variants
        metrics = {e["metric"]: e for e in paired_metrics(lc, stored)}
        commits = {r.get("fp:git_commit") for r in stored}
        out.append({"name": lc.spec.name, "cmp": cmp, "metrics": metrics, "commits": commits})
    return out


def table(results: Path = RESULTS) -> str:
    """The Markdown table (the README's, between :data:`BEGIN` and :data:`END`)."""
    entries = rows(results)
    p_holm = holm([float(e["cmp"]["p_value"]) for e in entries])
    lines = [
        "| campaign | pairs | MPTC survived | ID survived | only MPTC | only ID | MPTC - ID "
        "[95 % CI] | McNemar p | Holm p (all rows) | max CoM error [mm], MPTC / ID (p) "
        "| HF torque power [Nm^2], MPTC / ID (p) | commit |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for e, ph in zip(entries, p_holm, strict=True):
        c = e["cmp"]
        n = c["pairs"]
        k_ref, k_var = c["both"] + c["only_reference"], c["both"] + c["only_variant"]
        commit = ", ".join(sorted(str(x)[:7] for x in e["commits"]))
        lines.append(
            f"| `{e['name']}` | {n} | {_rate(k_ref, n)} | {_rate(k_var, n)} | "
            f"{c['only_reference']} | {c['only_variant']} | {c['diff']:+.3f} "
            f"[{c['diff_low']:+.3f}, {c['diff_high']:+.3f}] | {c['p_value']:.3g} | {ph:.3g} | "
            f"{_metric(e['metrics'], 'm:max_com_error_m', 1e3)} | "
            f"{_metric(e['metrics'], 'torque_hf_ms_Nm2', 1.0)} | {commit} |"
        )
    return "\n".join(lines)


def main() -> int:
    print(table())
    return 0


if __name__ == "__main__":
    sys.exit(main())
