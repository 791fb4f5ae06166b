"""issue 18 item 4: the paired difference of survival with its Newcombe interval, metrics on the
pairs where both survived, and ``t_fail_s`` at the first failure of any kind."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mptc.errors import ScenarioError
from mptc.run.metrics import first_failure_s
from mptc.sweep import load_campaign
from mptc.sweep.campaign import LoadedCampaign
from mptc.sweep.report import comparisons, paired_comparison, write_report
from mptc.sweep.stats import newcombe_paired, wilcoxon_paired
from mptc.sweep.trial import run_trial

# (both, only first, only second, neither) -> published 95 % limits of p1 - p2
PUBLISHED = [
    # Newcombe 1998, Stat Med 17:2635, Table II, method 10 (4 decimals)
    ((36, 12, 2, 0), (0.0569, 0.3404)),
    ((0, 30, 0, 0), (0.8395, 1.0)),
    ((27, 0, 0, 27), (-0.0351, 0.0351)),
    # Altman et al. 2000, "Statistics with confidence", table 6.2 (biostatUZH's example)
    ((14, 5, 0, 22), (0.011, 0.226)),
    # PHUSE CAMIS, "Confidence intervals for paired proportions" (6 decimals)
    ((20, 15, 6, 5), (0.002602, 0.369943)),
]


@pytest.mark.parametrize(("table", "limits"), PUBLISHED)
def test_newcombe_paired_interval_matches_published_values(table, limits):
    diff, lo, hi = newcombe_paired(*table)
    a, b, c, d = table
    assert diff == pytest.approx((b - c) / (a + b + c + d), abs=1e-12)
    digits = max(len(f"{x:.6f}".rstrip("0").split(".")[1]) for x in limits if x % 1)
    tol = 1e-4 if digits >= 4 else 1e-3  # half a unit of the last published digit, at most
    assert (lo, hi) == pytest.approx(limits, abs=tol)


@given(st.tuples(*[st.integers(0, 60)] * 4).filter(lambda t: sum(t) > 0))
def test_newcombe_interval_holds_the_difference_and_flips_with_the_pair(t):
    a, b, c, d = t
    diff, lo, hi = newcombe_paired(a, b, c, d)
    assert -1.0 <= lo <= diff <= hi <= 1.0
    assert all(math.isfinite(x) for x in (diff, lo, hi))
    rdiff, rlo, rhi = newcombe_paired(a, c, b, d)  # the two controllers swapped
    assert (rdiff, rlo, rhi) == pytest.approx((-diff, -hi, -lo), abs=1e-12)


def test_newcombe_refuses_an_empty_or_negative_table():
    with pytest.raises(ValueError, match="at least one pair"):
        newcombe_paired(0, 0, 0, 0)
    with pytest.raises(ValueError, match=">= 0"):
        newcombe_paired(3, -1, 0, 2)


def test_wilcoxon_paired_known_values():
    x = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]
    y = [v - d for v, d in zip(x, [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8], strict=True)]
    med, p = wilcoxon_paired(x, y)
    assert med == pytest.approx(0.45, abs=1e-12)
    assert p == pytest.approx(2 / 2**8, abs=1e-12)  # all 8 differences positive: exact
    assert wilcoxon_paired([1.0, 2.0], [1.0, 2.0]) == (0.0, 1.0)
    with pytest.raises(ValueError, match="finite"):
        wilcoxon_paired([1.0, math.nan], [1.0, 2.0])
    with pytest.raises(ValueError, match="non-empty"):
        wilcoxon_paired([], [])


CAMPAIGN = """name: stats
scenario: fixed-base-conflicting
duration: 0.1
trials: 20
seed: 1
variants:
  - {name: mptc, controller: mptc}
  - {name: id, controller: id}
  - {name: pd, controller: pdplus}
"""


def _campaign(tmp_path: Path, extra: str = "") -> LoadedCampaign:
    """The :data:`CAMPAIGN` with the lines ``extra``, written and loaded."""
    p = tmp_path / "c.yaml"
    p.write_text(CAMPAIGN + extra)
    return load_campaign(str(p))


def _rows() -> list[dict]:
    """mptc survives trials 0-15, id 0-7 and 16-19, pd all; each survivor's tracking error
    is its index (mptc's 1 lower); a failed trial's error is huge (it must not count)."""
    rows = []
    for v, alive in (("mptc", range(16)), ("id", [*range(8), *range(16, 20)]), ("pd", range(20))):
        for i in range(20):
            ok = i in alive
            err = (i + (0.0 if v == "mptc" else 1.0)) if ok else 1e6
            rows.append({"variant": v, "index": i, "survived": ok, "rms:A": err,
                         "torque_hf_ms_Nm2": 2.0 if v == "mptc" else 2.0 + 0.1 * i})  # fmt: skip
    return rows


def _compared(lc: LoadedCampaign) -> tuple[dict, dict]:
    """:func:`comparisons` of :func:`_rows`: survival by variant, metrics by (variant, metric)."""
    surv, met = comparisons(lc, _rows())
    return {e["variant"]: e for e in surv}, {(e["variant"], e["metric"]): e for e in met}


def test_metrics_are_compared_only_on_pairs_where_both_survived(tmp_path):
    surv, by = _compared(_campaign(tmp_path))
    e = by[("id", "rms:A")]
    assert e["pairs"] == 8  # trials 0-7: both survived (16-19: mptc failed, 8-15: id failed)
    assert e["median_diff"] == pytest.approx(-1.0, abs=1e-12)
    assert e["median_reference"] == pytest.approx(3.5, abs=1e-12)
    assert e["p_value"] == pytest.approx(2 / 2**8, abs=1e-12)
    assert e["family"] == "exploratory" and e["p_holm"] is None
    assert by[("pd", "rms:A")]["pairs"] == 16
    s = surv["id"]
    assert (s["both"], s["only_reference"], s["only_variant"], s["neither"]) == (8, 8, 4, 0)
    assert (s["diff"], s["diff_low"], s["diff_high"]) == pytest.approx(
        newcombe_paired(8, 8, 4, 0), abs=1e-12
    )


def test_primary_metrics_and_survival_are_one_holm_family(tmp_path):
    extra = "primary: [id, {variant: pd, metric: torque_hf_ms_Nm2}]\n"
    lc = _campaign(tmp_path, extra)
    s, m = _compared(lc)
    fam = [s["id"], m[("pd", "torque_hf_ms_Nm2")]]
    assert all(e["family"] == "primary" for e in fam)
    lo, hi = sorted(e["p_value"] for e in fam)
    assert sorted(e["p_holm"] for e in fam) == pytest.approx(
        [min(1, 2 * lo), max(min(1, 2 * lo), hi)]
    )
    assert s["pd"]["family"] == "exploratory" and m[("id", "rms:A")]["family"] == "exploratory"
    assert paired_comparison(lc, _rows())[0]["p_holm"] == pytest.approx(s["id"]["p_holm"])


def test_report_shows_the_interval_next_to_mcnemar_and_the_metric_table(tmp_path):
    lc = _campaign(tmp_path, "primary: [{variant: id, metric: rms:A}]\n")
    text = write_report(lc, _rows(), tmp_path).read_text()
    assert "| difference | 95 % Newcombe CI | McNemar p |" in text
    lo, hi = newcombe_paired(8, 8, 4, 0)[1:]
    assert f"| +0.200 | [{lo:+.3f}, {hi:+.3f}] |" in text
    assert "| mptc | id | rms:A | 8 | 3.5 | 4.5 | -1 | 0.00781 | primary | 0.00781 |" in text
    assert "nan" not in text.lower()


@pytest.mark.parametrize(
    ("primary", "says"),
    [
        ("[{variant: id, metric: rms_com}]", "not one the report compares"),
        ("[{variant: id, metric: rms:com}]", "has no task 'com'; its tasks: \\['A', 'B'"),
        ("[{variant: mptc, metric: rms:A}]", "compared with the first"),
        ("[id, id]", "twice"),
        ("[{variant: id, metric: rms:A}, {variant: id, metric: rms:A}]", "twice"),
        ("[{variant: id}]", "metric"),
    ],
)
def test_bad_primary_entries_are_refused_before_any_trial(tmp_path, primary, says):
    with pytest.raises(ScenarioError, match=says):
        _campaign(tmp_path, f"primary: {primary}\n")


def _t(n: int = 301, dt: float = 0.01) -> np.ndarray:
    return np.arange(n) * dt


def test_first_failure_is_the_first_tick_of_any_condition():
    t = _t()  # 0 .. 3 s
    h = np.full(len(t), 0.9)
    other = t >= 1.5  # a thigh on the floor from 1.5 s, the run goes on to 3 s
    assert first_failure_s(t, h, other, math.nan, 0.6) == pytest.approx(1.5, abs=1e-12)
    low = h.copy()
    low[t >= 2.0] = 0.5  # and the base below its fall height from 2 s: the earlier wins
    assert first_failure_s(t, low, other, math.nan, 0.6) == pytest.approx(1.5, abs=1e-12)
    assert first_failure_s(t, low, np.zeros(len(t), bool), math.nan, 0.6) == pytest.approx(2.0)
    assert first_failure_s(t, h, other, 0.7, 0.6) == pytest.approx(0.7)  # diverged first
    assert first_failure_s(t, h, np.zeros(len(t), bool), math.nan, 0.6) is None
    assert first_failure_s(t[:0], h[:0], other[:0], 0.0, 0.6) == pytest.approx(0.0)
    sinking = 0.9 - np.where(t > 2.5, (t - 2.5) * 0.4, 0.0)  # still falling at the end
    got = first_failure_s(t, sinking, np.zeros(len(t), bool), math.nan, 0.6)
    assert got is not None and 2.5 < got < 3.0
    assert sinking[t >= got].max() < 0.85 and sinking[t < got].min() >= 0.85 - 1e-12


def test_t_fail_s_of_a_run_whose_thigh_touches_the_floor_early(tmp_path):
    """Two traced trials had a thigh on the floor from ~1.5 s and t_fail_s at the end of the
    run. Here a push at 0.3 s brings Talos down onto its knees; with the fall height at 5 cm
    the run goes on to 2 s, and t_fail_s is when the first body other than the soles
    touched the floor, not the end."""
    p = tmp_path / "fall.yaml"
    p.write_text(
        "name: fall\nscenario: talos-stand\nduration: 2.0\ntrials: 1\nseed: 1\n"
        "set: ['fall_height=0.05', 'events=[{type: external_wrench, name: p, start: 0.3, "
        "end: 0.4, frame: base_link, wrench: [700, 0, 0, 0, 0, 0]}]']\n"
        "variants: [{name: mptc, controller: mptc}]\n"
    )
    lc = load_campaign(str(p))
    row = run_trial(lc, lc.spec.variants[0], 0)
    assert row["survived"] is False and row["m:simulated_s"] == pytest.approx(2.0, abs=1e-6)
    assert 0.4 < row["t_fail_s"] < 1.7  # the old t_fail_s: 2.0, the end of the run
