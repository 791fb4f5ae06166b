"""The model-error campaign set (issue 18 items 5-6): the files are the generator's, each
loads and passes every check `mptc sweep` runs before a trial, names its primary comparisons,
perturbs exactly its error type (or all of them), and runs ID at MPTC's impedance."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import pytest

pytest.importorskip("pydantic")

from mptc.campaigns import model_errors as me  # noqa: E402
from mptc.errors import GainError  # noqa: E402
from mptc.sweep.campaign import load_campaign  # noqa: E402
from mptc.sweep.gains import check_matched, format_table, gain_table  # noqa: E402

FOLDER = Path(str(resources.files("mptc.campaigns")))
NAMES = sorted(me.all_files())


def test_files_are_the_generators() -> None:
    on_disk = {p.name for p in FOLDER.glob("model-errors-*.yaml")}
    assert on_disk == set(NAMES), "run `python -m mptc.campaigns.model_errors`"
    for name, text in me.all_files().items():
        assert (FOLDER / name).read_text(encoding="utf-8") == text, name


def test_the_set_covers_three_robots_every_error_and_enough_trials() -> None:
    assert len(NAMES) == len(me.TASKS) * len(me.ARMS) == 60
    robots = {t.robot for t in me.TASKS.values()}
    assert robots == {me.TALOS, me.G1, me.GO2}
    total = sum(c["trials"] * len(c["variants"])
                for c in (me.campaign(t, a) for t in me.TASKS for a in me.ARMS))  # fmt: skip
    assert total >= 3000


def _types(c: dict) -> set[str]:
    """The error types a campaign mapping perturbs: its perturbation keys, its fixed
    ``simulator.*`` edits and its push."""
    keys = [*c.get("perturbations", {}), *(s.split("=")[0] for s in c["set"]
                                           if s.startswith("simulator."))]  # fmt: skip
    return {me.error_type(k) for k in keys} | ({"push"} if "push" in c else set())


@pytest.mark.parametrize("task", sorted(me.TASKS))
def test_each_arm_perturbs_its_error_type_only(task: str) -> None:
    for arm in me.ERROR_TYPES:
        c = me.campaign(task, arm)
        assert _types(c) == {arm}, (task, arm)
        # links lighter and heavier: every link's mass scale straddles 1
        if arm == "links":
            scales = [d["uniform"] for k, d in c["perturbations"].items()
                      if k.endswith(".mass_scale")]  # fmt: skip
            assert len(scales) >= 5 and all(lo < 1 < hi for lo, hi in scales)
            # every such link's CoM off too: a length range and a random direction per link
            coms = {k: d for k, d in c["perturbations"].items() if k.endswith(".com_offset")}
            assert len(coms) == len(scales) == len(me.TASKS[task].robot.links)
            assert all(d["magnitude"]["uniform"][0] == 0.0 and d["direction"] == "sphere"
                       for d in coms.values())  # fmt: skip
        if arm == "delay":
            grid = c["perturbations"]["simulator.plant.torque_delay"]["grid"]
            assert min(grid) == 0.0 and max(grid) == pytest.approx(0.003)
        if arm == "friction":  # per joint: one key per leg joint and kind
            n = len(me.TASKS[task].robot.leg_joints)
            assert len(c["perturbations"]) == 2 * n
    for arm in ("all", "all-seed2"):
        assert _types(me.campaign(task, arm)) == set(me.ERROR_TYPES), (task, arm)
    seeds = {me.campaign(task, a)["seed"] for a in me.ARMS}
    assert len(seeds) == len(me.ARMS)  # all-seed2 is a second seed, not a copy


def test_non_error_edits_are_the_tasks_and_the_gain_matching_only() -> None:
    for t, task in me.TASKS.items():
        for arm in me.ARMS:
            other = [s for s in me.campaign(t, arm)["set"] if not s.startswith("simulator.")]
            assert other == [*task.set, *me.matched_edits(task.scenario)]


def test_error_type_refuses_other_keys() -> None:
    with pytest.raises(ValueError, match="no error type"):
        me.error_type("simulator.plant.mass_scale")


@pytest.mark.parametrize("name", NAMES)
def test_campaign_loads_with_its_primary_comparisons(name: str) -> None:
    lc = load_campaign(name[:-5])  # the built-in name: every check of `mptc sweep`
    variants = [v.name for v in lc.spec.variants]
    assert variants[0] == "mptc" and "id" in variants
    assert lc.spec.primary == variants[1:]  # id (and hybrid): survival against MPTC
    walk = me.TASKS[next(t for t in me.TASKS if f"-{t}-" in name)].walk
    assert ("hybrid" in variants) == walk
    assert lc.spec.trials in (me.TRIALS_ALONE, me.TRIALS_ALL)


@pytest.mark.parametrize("task", sorted(me.TASKS))
def test_id_gains_match_mptc_impedance_at_the_initial_state(task: str) -> None:
    lc = load_campaign(f"model-errors-{task}-all")
    rows = check_matched(lc)
    id_rows = [g for g in rows if g.law == "id"]
    assert id_rows and all(g.variant in ("id", "hybrid") for g in id_rows)
    assert {g.task for g in rows if g.variant == "id"} == {g.task for g in rows
                                                          if g.variant == "mptc"}  # fmt: skip
    for g in id_rows:
        assert g.mismatch < 1e-6, (g.variant, g.task)
    assert "| id |" in format_table(rows)


def test_unmatched_id_gains_are_refused() -> None:
    """robustness-stand keeps talos-stand's id_gains of the angular momentum task."""
    lc = load_campaign("robustness-stand")
    bad = [g for g in gain_table(lc, lc.spec.variants[1]) if g.mismatch > 1e-6]
    assert [g.task for g in bad] == ["angular_momentum"]
    with pytest.raises(GainError, match="angular_momentum.*id_gains"):
        check_matched(lc)


def test_smoke_one_trial_per_variant(tmp_path: Path) -> None:
    """go2-stand, every error at once, 0.3 s: the sweep API runs both variants' trial 0."""
    import yaml

    from mptc.sweep import run_campaign
    from mptc.sweep.store import TrialStore

    c = me.campaign("go2-stand", "all")
    c.update(duration=0.3, trials=1, name="smoke")
    c["push"]["start"] = {"uniform": [0.05, 0.1]}
    f = tmp_path / "smoke.yaml"
    f.write_text(yaml.safe_dump(c), encoding="utf-8")
    out, ran = run_campaign(str(f), tmp_path / "out", workers=1, progress=False)
    assert ran == 2
    rows = TrialStore(out).rows()
    assert sorted(r["id"] for r in rows) == ["id-00000", "mptc-00000"]
    for r in rows:
        assert r.get("error") is None and isinstance(r["survived"], bool)
        vectors = {k for k, d in c["perturbations"].items() if "magnitude" in d}
        assert vectors and {f"p:{k}" for k in c["perturbations"] if k not in vectors} <= set(r)
        assert {f"p:{k}.{x}" for k in vectors for x in ("x", "y", "z", "norm")} <= set(r)
    assert (out / "report.md").is_file()


def test_cli_gains_prints_the_table_and_refuses_unmatched(capsys: pytest.CaptureFixture) -> None:
    from mptc.cli import main

    assert main(["sweep", "gains", "model-errors-go2-push-all"]) == 0
    out = capsys.readouterr().out
    assert "| id | com | id |" in out and "every ID law is matched" in out
    assert main(["sweep", "gains", "robustness-stand"]) == 2
    captured = capsys.readouterr()
    assert "| id | angular_momentum | id |" in captured.out  # the table, then the refusal
    assert "angular_momentum" in captured.err and "id_gains" in captured.err
    assert main(["sweep", "gains"]) == 2
    assert "give the campaign" in capsys.readouterr().err


def test_docs_state_the_set_s_trial_counts() -> None:
    doc = (Path(__file__).parents[1] / "docs" / "sweep.md").read_text(encoding="utf-8")
    assert f"{me.trial_count():,} trials" in doc
    assert f"({me.trial_count(('all', 'all-seed2')):,}" in doc
    assert f"**{me.estimated_hours():.0f} h**" in doc


def test_robustness_walk_id_matched_is_matched_on_every_task(
    capsys: pytest.CaptureFixture,
) -> None:
    """Its angular-momentum task kept talos-walk's hand-set kp 1, kd 5 (issue 18's last note)."""
    from mptc.cli import main

    assert main(["sweep", "gains", "robustness-walk", "--variant", "id-matched"]) == 0
    out = capsys.readouterr().out
    for task in ("dcm", "angular_momentum", "torso", "posture_legs", "posture_upper"):
        assert f"| id-matched | {task} | id |" in out
    assert "| mptc |" not in out and "every ID law is matched" in out
    assert main(["sweep", "gains", "robustness-walk", "--variant", "nope"]) == 2
    assert "has no variant 'nope'" in capsys.readouterr().err
