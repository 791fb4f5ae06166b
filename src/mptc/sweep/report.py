"""The campaign report: survival with 95 % Wilson intervals per variant and perturbation
level, the paired comparisons with the first variant (survival: McNemar p and the Newcombe
interval of the difference; metrics on the trials both survived: Wilcoxon; the ``primary``
family Holm-corrected), error distributions, and plots (``report.md``, ``survival.png``,
``errors.png``). The statistics themselves are in :mod:`mptc.sweep.stats`.

Made from the stored rows alone (:func:`report_dir`: ``results.parquet`` and the campaign's
resolved content ``campaign.json`` of the output folder), so ``mptc sweep report DIR`` re-makes
every table and plot of a finished campaign without the campaign file or a rerun. Error rows
(a trial that raised or timed out) are listed, not counted as survived or failed.

Levels: the values of a ``choice``/``grid`` perturbation; a continuous one is cut into four
bins at the quartiles of all trials (two halves below 20 trials) (the same edges for every variant, so trial i of two
variants, which share their perturbations, fall in the same bin).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from mptc.errors import ConfigurationError
from mptc.extras import needs
from mptc.sweep.campaign import Campaign, Distribution, LoadedCampaign, primary_key
from mptc.sweep.stats import (
    PAIRED_METRICS,
    holm,
    mcnemar_exact,
    newcombe_paired,
    wilcoxon_paired,
    wilson,
)

#: the resolved campaign of an output folder (what the report needs besides the rows)
CAMPAIGN_FILE = "campaign.json"
#: the per-trial table of an output folder
TABLE_FILE = "results.parquet"


def save_campaign(out: Path, lc: LoadedCampaign) -> None:
    """``OUT/campaign.json``: the resolved campaign (its spec and the campaign file's name)."""
    tmp = out / (CAMPAIGN_FILE + ".tmp")
    tmp.write_text(json.dumps({"file": lc.file, "campaign": lc.spec.model_dump(mode="json")},
                              indent=1, sort_keys=True) + "\n")  # fmt: skip
    tmp.replace(out / CAMPAIGN_FILE)


def read_rows(out: Path) -> list[dict[str, Any]]:
    """The rows of ``OUT/results.parquet`` (a column a row has no value of is left out)."""
    with needs("sweep"):
        import pyarrow.parquet as pq
    table = pq.read_table(out / TABLE_FILE)
    return [{k: v for k, v in r.items() if v is not None} for r in table.to_pylist()]


def report_dir(out: str | Path) -> Path:
    """Re-make ``report.md`` and the plots of the campaign folder ``out`` from its stored rows
    (``results.parquet``) and ``campaign.json``; ConfigurationError if either is missing."""
    lc, rows = load_folder(out)
    return write_report(lc, rows, Path(out))


def load_folder(out: str | Path) -> tuple[LoadedCampaign, list[dict[str, Any]]]:
    """The resolved campaign and the stored rows of the campaign folder ``out``
    (``campaign.json``, ``results.parquet``); ConfigurationError if either is missing."""
    out = Path(out)
    missing = [f for f in (CAMPAIGN_FILE, TABLE_FILE) if not (out / f).is_file()]
    if missing:
        raise ConfigurationError(
            f"{out} is not a campaign folder with rows: no {' and no '.join(missing)} (made by "
            "`mptc sweep CAMPAIGN --out DIR` once a trial finished)"
        )
    try:
        stored = json.loads((out / CAMPAIGN_FILE).read_text())
        spec = Campaign.model_validate(stored["campaign"])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ConfigurationError(f"{out / CAMPAIGN_FILE} is damaged ({exc})") from None
    return LoadedCampaign(spec, str(stored.get("file", "")), {}), read_rows(out)


def _finished(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows of trials that ran to their end (not error rows)."""
    return [r for r in rows if "error" not in r and r.get("survived") is not None]


def _levels(lc: LoadedCampaign, rows: list[dict[str, Any]], key: str) -> list[tuple[str, Any]]:
    """(label, predicate on a value) per level of perturbation column ``key``."""
    name = key[2:]
    dist = lc.spec.perturbations.get(name)
    if isinstance(dist, Distribution) and dist.levels is not None:
        return [(f"{v:g}", lambda x, v=v: x == v) for v in sorted(set(dist.levels))]
    vals = np.array([r[key] for r in rows if key in r], dtype=float)
    if len(vals) == 0:
        return []
    nb = 4 if len(vals) >= 20 else 2  # quartiles; halves for a handful of trials
    edges = np.quantile(vals, np.linspace(0.0, 1.0, nb + 1))
    out = []
    for i in range(nb):
        lo, hi = edges[i], edges[i + 1]
        last = i == nb - 1
        out.append((f"[{lo:.3g}, {hi:.3g}{']' if last else ')'}",
                    lambda x, lo=lo, hi=hi, last=last: lo <= x <= hi if last else lo <= x < hi))  # fmt: skip
    return out


def survival_table(lc: LoadedCampaign, rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One entry per variant and level (level "all" first): n, survived, rate, Wilson CI."""
    out = []
    rows = _finished(rows)
    components = {c for c in lc.spec.vector_columns() if not c.endswith(".norm")}
    # a vector's survival by its length (its components' bins say little)
    pkeys = sorted({k for r in rows for k in r if k.startswith("p:") and k[2:] not in components})
    for v in lc.spec.variants:
        mine = [r for r in rows if r["variant"] == v.name]
        groups: list[tuple[str, str, list[dict[str, Any]]]] = [("all", "", mine)]
        for key in pkeys:
            for label, pred in _levels(lc, rows, key):
                groups.append((key[2:], label, [r for r in mine if key in r and pred(r[key])]))
        for key, label, rs in groups:
            k = sum(bool(r["survived"]) for r in rs)
            lo, hi = wilson(k, len(rs))
            out.append({"variant": v.name, "perturbation": key, "level": label, "n": len(rs),
                        "survived": k, "rate": k / len(rs) if rs else math.nan,
                        "ci_low": lo, "ci_high": hi})  # fmt: skip
    return out


def _survival_by_trial(rows: list[dict[str, Any]]) -> dict[tuple[str, int], bool]:
    return {(r["variant"], r["index"]): bool(r["survived"]) for r in _finished(rows)}


def _survival_pairs(lc: LoadedCampaign, rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Each variant against the first on the trials both finished: the 2x2 table, the exact
    McNemar p and the paired difference of survival with its Newcombe interval."""
    by = _survival_by_trial(rows)
    ref = lc.spec.variants[0].name
    out: list[dict[str, Any]] = []
    for v in lc.spec.variants[1:]:
        idx = [i for i in range(lc.spec.trials) if (ref, i) in by and (v.name, i) in by]
        ab = [(by[(ref, i)], by[(v.name, i)]) for i in idx]
        both = sum(x and y for x, y in ab)
        neither = sum(not x and not y for x, y in ab)
        only_ref = sum(x and not y for x, y in ab)
        only_v = sum(y and not x for x, y in ab)
        diff, lo, hi = (newcombe_paired(both, only_ref, only_v, neither) if idx
                        else (math.nan, math.nan, math.nan))  # fmt: skip
        out.append({"reference": ref, "variant": v.name, "pairs": len(idx), "both": both,
                    "neither": neither, "only_reference": only_ref, "only_variant": only_v,
                    "p_value": mcnemar_exact(only_ref, only_v), "diff": diff,
                    "diff_low": lo, "diff_high": hi})  # fmt: skip
    return out


def _metric_keys(rows: list[dict[str, Any]]) -> list[str]:
    """The paired metrics (:data:`PAIRED_METRICS`, every ``rms:<task>``) the rows have."""
    have = {k for r in rows for k in r}
    fixed = [k for k in PAIRED_METRICS if k in have]
    return fixed + sorted(k for k in have if k.startswith("rms:"))


def _metric_value(row: dict[str, Any] | None, key: str) -> float | None:
    v = None if row is None else row.get(key)
    if v is None or isinstance(v, bool):
        return None
    x = float(v)
    return x if math.isfinite(x) else None


def _metric_pairs(lc: LoadedCampaign, rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Each variant against the first, per paired metric, on the trials where both survived
    and both have a finite value: n pairs, the medians, the median paired difference
    (reference - variant) and the Wilcoxon signed-rank p. The primary metrics of the campaign
    are listed even without a pair (p = 1: counted in the family, no evidence)."""
    fin = {(r["variant"], r["index"]): r for r in _finished(rows) if r["survived"]}
    ref = lc.spec.variants[0].name
    keys = _metric_keys(rows)
    keys += [k for _, k in map(primary_key, lc.spec.primary) if k != "survived" and k not in keys]
    out: list[dict[str, Any]] = []
    for v in lc.spec.variants[1:]:
        for key in keys:
            x, y = [], []
            for i in range(lc.spec.trials):
                a = _metric_value(fin.get((ref, i)), key)
                b = _metric_value(fin.get((v.name, i)), key)
                if a is not None and b is not None:
                    x.append(a)
                    y.append(b)
            e: dict[str, Any] = {"reference": ref, "variant": v.name, "metric": key,
                                 "pairs": len(x)}  # fmt: skip
            if x:
                med, p = wilcoxon_paired(x, y)
                e.update(median_reference=float(np.median(x)), median_variant=float(np.median(y)),
                         median_diff=med, p_value=p)  # fmt: skip
            elif (v.name, key) in set(map(primary_key, lc.spec.primary)):
                e.update(median_reference=None, median_variant=None, median_diff=None, p_value=1.0)
            else:
                continue
            out.append(e)
    return out


def comparisons(
    lc: LoadedCampaign, rows: list[dict[str, Any]]
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """(survival comparisons, metric comparisons) of every variant with the first. The
    campaign's ``primary`` comparisons, of either kind, are one family, Holm-corrected
    (``family`` "primary", ``p_holm``); every other is "exploratory" (``p_holm`` None)."""
    surv, met = _survival_pairs(lc, rows), _metric_pairs(lc, rows)
    wanted = set(map(primary_key, lc.spec.primary))
    family = [e for e in surv if (e["variant"], "survived") in wanted]
    family += [e for e in met if (e["variant"], e["metric"]) in wanted]
    for e, p in zip(family, holm([float(e["p_value"]) for e in family]), strict=True):
        e["family"], e["p_holm"] = "primary", p
    for e in surv + met:
        e.setdefault("family", "exploratory")
        e.setdefault("p_holm", None)
    return surv, met


def paired_comparison(lc: LoadedCampaign, rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Each variant against the first on the trials both finished (trial i of two variants
    shares its perturbations): how many survived in both, neither, only the first, only the
    other; the exact two-sided McNemar p of the discordant pairs; ``diff`` the paired
    difference of survival rates (first - other) with its 95 % Newcombe interval
    (``diff_low``, ``diff_high``); family and Holm p (:func:`comparisons`)."""
    return comparisons(lc, rows)[0]


def paired_metrics(lc: LoadedCampaign, rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The metric comparisons of :func:`comparisons` (on the pairs where both survived)."""
    return comparisons(lc, rows)[1]


def _fmt(x: float | None, spec: str = ".4g") -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def _comparison_lines(lc: LoadedCampaign, rows: list[dict[str, Any]]) -> list[str]:
    """The report's two tables of paired comparisons (survival, then metrics)."""
    surv, met = comparisons(lc, rows)
    lines: list[str] = []
    if surv:
        lines += ["", "Paired (trial i of both sees the same plant and push): survived in both, "
                  "neither, only one; the difference of survival rates (reference - variant) "
                  "with its 95 % Newcombe interval (hybrid score, method 10 of Newcombe 1998) "
                  "and the exact McNemar p of the discordant pairs. The campaign's `primary` "
                  "comparisons are one family, Holm-corrected; the others are exploratory "
                  "(uncorrected p, no claim).", "",
                  "| reference | variant | pairs | both | neither | only reference | only variant "
                  "| difference | 95 % Newcombe CI | McNemar p | family | Holm p |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
        for e in surv:
            ci = "-" if e["pairs"] == 0 else f"[{e['diff_low']:+.3f}, {e['diff_high']:+.3f}]"
            lines.append(f"| {e['reference']} | {e['variant']} | {e['pairs']} | {e['both']} | "
                         f"{e['neither']} | {e['only_reference']} | {e['only_variant']} | "
                         f"{_fmt(e['diff'], '+.3f')} | {ci} | {e['p_value']:.3g} | "
                         f"{e['family']} | {_fmt(e['p_holm'], '.3g')} |")  # fmt: skip
    if met:
        lines += ["", "Metrics on the trials both survived (the same plants and pushes, "
                  "survivors of both): n pairs, medians, the median of the paired differences "
                  "(reference - variant; negative: the reference's is smaller) and the "
                  "Wilcoxon signed-rank p. Exploratory unless the campaign's `primary` lists "
                  "the metric.", "",
                  "| reference | variant | metric | pairs | median reference | median variant "
                  "| median difference | Wilcoxon p | family | Holm p |",
                  "|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
        for e in met:
            lines.append(f"| {e['reference']} | {e['variant']} | {e['metric']} | {e['pairs']} | "
                         f"{_fmt(e['median_reference'])} | {_fmt(e['median_variant'])} | "
                         f"{_fmt(e['median_diff'], '+.4g')} | {e['p_value']:.3g} | "
                         f"{e['family']} | {_fmt(e['p_holm'], '.3g')} |")  # fmt: skip
    return lines


def write_report(lc: LoadedCampaign, rows: list[dict[str, Any]], out: Path) -> Path:
    """``report.md`` with the survival table and error summaries, plus the plots."""
    errors = [r for r in rows if "error" in r or r.get("survived") is None]
    rows = _finished(rows)
    table = survival_table(lc, rows)
    lines = [f"# Campaign {lc.name}", "", lc.spec.description.strip(), "",
             f"{len(rows) + len(errors)} trials finished of {len(lc.trial_ids())}; base scenario "
             f"`{lc.spec.scenario}`, seed {lc.spec.seed}.", "",
             "| variant | perturbation | level | n | survived | rate | 95 % Wilson CI |",
             "|---|---|---|---|---|---|---|"]  # fmt: skip
    for e in table:
        lines.append(f"| {e['variant']} | {e['perturbation'] or 'all'} | {e['level'] or '-'} | "
                     f"{e['n']} | {e['survived']} | {e['rate']:.3f} | "
                     f"[{e['ci_low']:.3f}, {e['ci_high']:.3f}] |")  # fmt: skip
    lines += _comparison_lines(lc, rows)
    metrics = [k for k in ("m:max_com_error_m", "m:max_dcm_error_m", "torque_hf_ms_Nm2",
                           "m:qp_failures") if any(k in r for r in rows)]  # fmt: skip
    if metrics:
        lines += [
            "",
            "| variant | metric | median | 90 % quantile | max |",
            "|---|---|---|---|---|",
        ]
        for v in lc.spec.variants:
            for k in metrics:
                x = np.array([float(r[k]) for r in rows if r["variant"] == v.name
                              and r.get(k) is not None], dtype=float)  # fmt: skip
                x = x[np.isfinite(x)]
                if len(x):
                    lines.append(f"| {v.name} | {k.split(':')[-1]} | {np.median(x):.4g} | "
                                 f"{np.quantile(x, 0.9):.4g} | {x.max():.4g} |")  # fmt: skip
    if errors:
        lines += ["", f"{len(errors)} trials ended in an error (not counted above; delete their "
                  "trials/<id>.json to run them again):", "", "| trial | error |", "|---|---|"]  # fmt: skip
        for r in sorted(errors, key=lambda r: str(r["id"])):
            lines.append(f"| {r['id']} | {str(r.get('error', '')).replace('|', '/')} |")
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    _plots(lc, rows, table, metrics, out)
    return path


def _plots(lc: LoadedCampaign, rows: list[dict[str, Any]], table: list[dict[str, Any]],
           metrics: list[str], out: Path) -> None:  # fmt: skip
    with needs("sweep"):
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

    keys = sorted({e["perturbation"] for e in table if e["perturbation"] != "all"})
    if keys:
        ncol = min(3, len(keys))
        nrow = math.ceil(len(keys) / ncol)
        fig, axes = plt.subplots(nrow, ncol, figsize=(4.6 * ncol, 3.4 * nrow), squeeze=False)
        for ax in axes.ravel()[len(keys) :]:
            ax.set_visible(False)
        for ax, key in zip(axes.ravel(), keys, strict=False):
            for v in lc.spec.variants:
                es = [e for e in table if e["variant"] == v.name and e["perturbation"] == key]
                x = np.arange(len(es))
                y = np.array([e["rate"] for e in es])
                lo = y - np.array([e["ci_low"] for e in es])
                hi = np.array([e["ci_high"] for e in es]) - y
                ax.errorbar(x, y, yerr=[lo, hi], marker="o", capsize=3, label=v.name)
                ax.set_xticks(x, [e["level"] for e in es], rotation=30, fontsize=7)
            ax.set_title(key, fontsize=9)
            ax.set_ylim(-0.05, 1.05)
            ax.set_ylabel("survival rate (95 % Wilson CI)")
        axes[0][0].legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out / "survival.png", dpi=110)
        plt.close(fig)
    if metrics:
        fig, axes = plt.subplots(1, len(metrics), figsize=(4 * len(metrics), 3.4), squeeze=False)
        for ax, k in zip(axes[0], metrics, strict=True):
            data = []
            for v in lc.spec.variants:
                x = np.array([float(r[k]) for r in rows if r["variant"] == v.name
                              and r.get(k) is not None], dtype=float)  # fmt: skip
                data.append(x[np.isfinite(x)])
            ax.boxplot(data, tick_labels=[v.name for v in lc.spec.variants])
            ax.set_title(k.split(":")[-1], fontsize=9)
        fig.tight_layout()
        fig.savefig(out / "errors.png", dpi=110)
        plt.close(fig)
