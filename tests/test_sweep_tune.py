"""Fair gains, second arm (issue 18 item 6): `mptc sweep tune` tunes every variant's gain
scale by one procedure, on the nominal plant, with the same budget, on tuning trials whose
draws are not the evaluation's."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

pytest.importorskip("pydantic")

from mptc.errors import ConfigurationError  # noqa: E402
from mptc.safe_yaml import parse_yaml, read_text  # noqa: E402
from mptc.scenarios import loader  # noqa: E402
from mptc.sweep.campaign import Campaign, LoadedCampaign, load_campaign  # noqa: E402
from mptc.sweep.gains import check_matched  # noqa: E402
from mptc.sweep.tune import (  # noqa: E402
    candidate_name,
    scaled_tasks,
    score,
    tune,
    tuning_campaign,
)
from test_sweep import TINY as SWEEP_TINY  # noqa: E402

#: test_sweep's tiny campaign (a fixed-base leg, 0.15 s) with a push and a primary comparison
TINY = (
    SWEEP_TINY
    + """primary: [id]
push:
  frame: leg_left_4_link
  start: {uniform: [0.02, 0.05]}
  duration: 0.02
  force: {uniform: [5, 20]}
"""
)


@pytest.fixture
def tiny(tmp_path: Path) -> Path:
    p = tmp_path / "tiny.yaml"
    p.write_text(TINY, encoding="utf-8")
    return p


def _row(variant: str, s: float, survived: bool, rms: float, hf: float = 1.0) -> dict:
    return {"variant": candidate_name(variant, s), "survived": survived, "rms:a": rms,
            "torque_hf_ms_Nm2": hf}  # fmt: skip


def test_score_ranks_survival_then_cost_then_the_scale_nearest_one() -> None:
    rows = [_row("v", 0.5, True, 1.0), _row("v", 0.5, True, 1.0),
            _row("v", 1.0, True, 2.0), _row("v", 1.0, False, 9.0),
            _row("v", 2.0, True, 4.0), _row("v", 2.0, True, 4.0)]  # fmt: skip
    ranked = score(rows, "v", (0.5, 1.0, 2.0))
    assert [c["scale"] for c in ranked] == [0.5, 2.0, 1.0]  # 2 survived beat 1, then cost
    assert [c["survived"] for c in ranked] == [2, 2, 1]
    # cost: every column over its median on the survived trials (rms 2.0, hf 1.0 here)
    assert ranked[0]["cost"] == pytest.approx((1.0 / 2.0 + 1.0) / 2)
    # equal survivals and cost: the scale nearest the campaign's own gains
    tied = [_row("v", s, True, 1.0) for s in (0.25, 4.0, 0.5)]
    assert score(tied, "v", (0.25, 4.0, 0.5))[0]["scale"] == 0.5
    # no survivor at a scale: an infinite cost, ranked last
    dead = [_row("v", 1.0, True, 1.0), _row("v", 3.0, False, 1.0)]
    assert score(dead, "v", (3.0, 1.0))[-1] == {"scale": 3.0, "trials": 1, "survived": 0,
                                                 "cost": math.inf}  # fmt: skip


def test_scaled_tasks_scale_k_by_s_and_d_by_its_root() -> None:
    """g1-walk: the walking stack expanded, damping_ratio kept, id_gains scaled alike."""
    path = loader.scenario_path("g1-walk")
    raw = parse_yaml(read_text(path), str(path))
    lc = LoadedCampaign(Campaign(name="w", scenario="g1-walk", trials=1, seed=0), "w", raw)
    v = lc.spec.variants[0]
    one, four = scaled_tasks(lc, v, 1.0), scaled_tasks(lc, v, 4.0)
    assert [t["name"] for t in one] == [t["name"] for t in four]
    assert {"dcm", "angular_momentum", "torso"} <= {t["name"] for t in one}
    for a, b in zip(one, four, strict=True):
        assert b["K"] == pytest.approx(_times(a["K"], 4.0))
        if a.get("D") is not None:
            assert b["D"] == pytest.approx(_times(a["D"], 2.0))
        else:
            assert b["damping_ratio"] == a["damping_ratio"]
        if a.get("id_gains"):
            assert b["id_gains"]["kp"] == pytest.approx(_times(a["id_gains"]["kp"], 4.0))
            assert b["id_gains"]["kd"] == pytest.approx(_times(a["id_gains"]["kd"], 2.0))
    assert any(t.get("id_gains") for t in one) and any(t.get("damping_ratio") for t in one)


def _times(x: object, s: float) -> object:
    return [_times(v, s) for v in x] if isinstance(x, list) else float(x) * s  # type: ignore[arg-type]


def test_tuning_trials_are_nominal_and_drawn_apart_from_the_evaluation(tiny: Path) -> None:
    lc = load_campaign(str(tiny))
    c = tuning_campaign(lc, (0.5, 2.0), 6)
    assert "perturbations" not in c and c["seed"] != lc.spec.seed
    # a scenario file next to the campaign is named by its absolute path
    (tiny.parent / "mine.yaml").write_text(
        read_text(loader.scenario_path("fixed-base-conflicting")), encoding="utf-8"
    )
    mine = tiny.parent / "mine-campaign.yaml"
    mine.write_text(TINY.replace("scenario: fixed-base-conflicting", "scenario: mine.yaml"))
    assert tuning_campaign(load_campaign(str(mine)), (1.0,), 1)["scenario"] == str(
        (tiny.parent / "mine.yaml").resolve()
    )
    assert [v["name"] for v in c["variants"]] == ["mptc-x0.5", "mptc-x2", "id-x0.5", "id-x2"]
    f = tiny.parent / "t.yaml"
    import yaml

    f.write_text(yaml.safe_dump(c), encoding="utf-8")
    tl = load_campaign(str(f))
    for i in range(6):
        ev, tu = lc.sample(i), tl.sample(i)
        assert "simulator.plant.mass_scale" not in tu
        assert all(ev[k] != tu[k] for k in ("push.start_s", "push.force_N", "push.angle_rad"))


def test_tune_gives_every_variant_the_same_budget_and_a_matched_tuned_campaign(
    tiny: Path, tmp_path: Path
) -> None:
    res = tune(str(tiny), tmp_path / "out", (0.5, 2.0), 1, workers=1, progress=False)
    stored = json.loads((tmp_path / "out" / "tuning.json").read_text())
    assert stored == json.loads(json.dumps(res))
    assert set(res["variants"]) == {"mptc", "id"}
    for e in res["variants"].values():  # the same candidates and trials for each controller
        assert sorted((c["scale"], c["trials"]) for c in e["candidates"]) == [(0.5, 1), (2.0, 1)]
        assert e["chosen"] in (0.5, 2.0)
    tuned = load_campaign(res["tuned"])
    assert tuned.name == "tiny-tuned" and tuned.spec.seed == 5  # evaluated on its own seed
    assert tuned.spec.scenario == "fixed-base-conflicting"  # a built-in stays a name
    assert tuned.spec.primary == ["id"] and tuned.spec.trials == 3
    base = load_campaign(str(tiny))
    for v in tuned.spec.variants:
        s = res["variants"][v.name]["chosen"]
        edit = v.set[-1]
        assert edit.startswith("tasks=")
        expect = scaled_tasks(base, base.spec.variants[[x.name for x in tuned.spec.variants]
                                                      .index(v.name)], s)  # fmt: skip
        import yaml

        assert yaml.safe_load(edit[len("tasks=") :]) == expect
    check_matched(tuned)  # ID still at MPTC's (scaled) impedance where both chose alike
    assert (tmp_path / "out" / "tuning" / "results.parquet").is_file()


@pytest.mark.parametrize(
    ("scales", "trials", "says"),
    [
        ((0.5, -1.0), 1, "numbers > 0"),
        ((1.0, 1.0), 1, "twice"),
        ((), 1, "numbers > 0"),
        ((1.0,), 0, "whole number >= 1"),
    ],  # fmt: skip
)
def test_bad_tuning_arguments_are_refused(tiny: Path, scales, trials, says) -> None:
    with pytest.raises(ConfigurationError, match=says):
        tune(str(tiny), None, scales, trials, workers=1, progress=False)


def test_cli_tune(tiny: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    from mptc.cli import main

    assert main(["sweep", "tune", str(tiny), "--scales", "x,1"]) == 2
    assert "comma-separated list of numbers" in capsys.readouterr().err
    assert main(["sweep", "tune"]) == 2
    assert "give the campaign" in capsys.readouterr().err
    out = tmp_path / "cli"
    args = ["sweep", "tune", str(tiny), "--scales", "1", "--tuning-trials", "1", "--workers",
            "1", "--out", str(out), "--quiet"]  # fmt: skip
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "| mptc | 1 | 1/1 |" in text and "tiny-tuned.yaml" in text
