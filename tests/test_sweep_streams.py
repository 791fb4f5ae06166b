"""Random streams of a campaign's trials (issue 18 item 3) and vector perturbations (per-link
CoM offsets, a length and a random direction): every draw comes from the trial's own seed,
one stream per key, and a second seed changes them."""

from __future__ import annotations

import typing
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pydantic")

from pydantic import BaseModel  # noqa: E402

from mptc.errors import ScenarioError  # noqa: E402
from mptc.scenarios import schema as S  # noqa: E402
from mptc.sweep.campaign import RANDOM_SEED_KEYS, Campaign, load_campaign, stream  # noqa: E402

COM = "simulator.plant.links.leg_left_4_link.com_offset"
BASE = """name: vec
scenario: fixed-base-conflicting
duration: 0.05
trials: 30
seed: 11
variants: [{name: mptc, controller: mptc}, {name: id, controller: id}]
perturbations:
  simulator.plant.links.leg_left_4_link.com_offset:
    magnitude: {uniform: [0.0, 0.02]}
    direction: sphere
  simulator.plant.mass_scale: {uniform: [0.9, 1.1]}
"""


def _campaign(tmp_path: Path, text: str, name: str = "c.yaml"):
    f = tmp_path / name
    f.write_text(text, encoding="utf-8")
    return load_campaign(str(f))


def _vectors(lc, key: str = COM) -> np.ndarray:
    rows = [lc.sample(i) for i in range(lc.spec.trials)]
    return np.array([[r[f"{key}.{c}"] for c in "xyz"] for r in rows])


def test_a_vector_key_draws_a_length_and_a_direction_per_trial(tmp_path: Path) -> None:
    lc = _campaign(tmp_path, BASE)
    v = _vectors(lc)
    norms = np.linalg.norm(v, axis=1)
    assert np.all(norms <= 0.02 + 1e-12) and len(set(np.round(norms, 12))) == 30
    assert np.allclose(norms, [lc.sample(i)[f"{COM}.norm"] for i in range(30)], atol=1e-12)
    # directions spread over the sphere: every axis takes both signs
    assert all((v[:, a] > 0).any() and (v[:, a] < 0).any() for a in range(3))
    # the edit the trial applies is the vector itself, one key
    edits = lc.trial_overrides(lc.spec.variants[0], 3)
    mine = [e for e in edits if e.startswith(COM)]
    assert mine == [f"{COM}={[float(x) for x in v[3]]!r}"]


def test_vector_draws_are_reproducible_and_independent_of_other_keys(tmp_path: Path) -> None:
    a = _campaign(tmp_path, BASE, "a.yaml")
    again = _campaign(tmp_path, BASE, "again.yaml")
    other = "simulator.plant.links.leg_left_5_link.com_offset"
    more = BASE + (f"  {other}:\n    magnitude: {{uniform: [0.0, 0.01]}}\n"
                   "  simulator.plant.coulomb_friction: {uniform: [0.0, 1.0]}\n")  # fmt: skip
    b = _campaign(tmp_path, more, "b.yaml")
    assert np.array_equal(_vectors(a), _vectors(again))  # reproducible
    assert np.array_equal(_vectors(a), _vectors(b))  # two more keys change nothing of it
    assert [a.sample(i)["simulator.plant.mass_scale"] for i in range(30)] == [
        b.sample(i)["simulator.plant.mass_scale"] for i in range(30)
    ]
    # the second vector is its own stream: not a copy or a scaled copy of the first
    u, w = _vectors(b), _vectors(b, other)
    cos = np.sum(u * w, axis=1) / np.linalg.norm(u, axis=1) / np.linalg.norm(w, axis=1)
    assert np.abs(cos).max() < 1 - 1e-6
    # the draw is the key's stream of the trial: length first, then the direction
    rng = stream(11, 4, COM)
    length = rng.uniform(0.0, 0.02)
    d = rng.standard_normal(3)
    assert np.allclose(_vectors(a)[4], length * d / np.linalg.norm(d), rtol=0, atol=1e-15)


def test_a_vector_key_in_the_row_and_the_report(tmp_path: Path) -> None:
    from mptc.sweep import run_campaign
    from mptc.sweep.report import survival_table
    from mptc.sweep.store import TrialStore

    text = BASE.replace("trials: 30", "trials: 2")
    f = tmp_path / "v.yaml"
    f.write_text(text, encoding="utf-8")
    out, ran = run_campaign(str(f), tmp_path / "out", workers=1, progress=False)
    assert ran == 4
    rows = TrialStore(out).rows()
    for r in rows:
        assert r.get("error") is None, r.get("error")
        assert {f"p:{COM}.{c}" for c in ("x", "y", "z", "norm")} <= set(r)
    lc = load_campaign(str(f))
    levels = {t["perturbation"] for t in survival_table(lc, rows)}
    assert f"{COM}.norm" in levels and f"{COM}.x" not in levels  # binned by its length


@pytest.mark.parametrize(
    ("dist", "says"),
    [
        ("{magnitude: {uniform: [-0.01, 0.02]}}", "magnitude is a vector's length"),
        ("{magnitude: {normal: [0.0, 0.01]}}", "magnitude is a vector's length"),
        ("{magnitude: {uniform: [0.0, 0.02]}, direction: cube}", "direction"),
        ("{magnitude: {uniform: [0.0, 0.02]}, lenght: 1}", "unknown key"),
    ],
)
def test_bad_vector_distributions_are_refused(tmp_path: Path, dist: str, says: str) -> None:
    text = BASE.replace("\n    magnitude: {uniform: [0.0, 0.02]}\n    direction: sphere",
                        f" {dist}")  # fmt: skip
    with pytest.raises(ScenarioError, match=says):
        _campaign(tmp_path, text)


def test_a_vector_on_a_number_key_is_refused_before_any_trial(tmp_path: Path) -> None:
    text = BASE + "  simulator.plant.torque_delay: {magnitude: {uniform: [0.0, 0.001]}}\n"
    with pytest.raises(ScenarioError, match="perturbations.simulator.plant.torque_delay"):
        _campaign(tmp_path, text)


def test_a_column_of_a_vector_key_cannot_be_a_key_itself() -> None:
    raw = {"name": "x", "scenario": "s", "trials": 1, "seed": 0,
           "perturbations": {"a.b": {"magnitude": {"uniform": [0, 1]}},
                             "a.b.x": {"uniform": [0, 1]}}}  # fmt: skip
    with pytest.raises(ValueError, match="'a.b.x' is a column of the vector key 'a.b'"):
        Campaign.model_validate(raw)


def _seed_fields(model: type[BaseModel], prefix: str = "") -> set[str]:
    """The dotted path of every field named ``seed`` in a pydantic model, recursively."""
    out: set[str] = set()
    for name, f in model.model_fields.items():
        path = f"{prefix}{name}"
        if name == "seed":
            out.add(path)
        for t in _models(f.annotation):
            out |= _seed_fields(t, path + ".")
    return out


def _models(annotation: object) -> list[type[BaseModel]]:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return [m for a in typing.get_args(annotation) for m in _models(a)]


def test_every_seed_of_a_scenario_is_drawn_per_trial() -> None:
    """A random section added to the scenario schema with its own fixed ``seed`` would give
    every trial the same sequence: each must be one of the keys the sweep draws per trial."""
    assert _seed_fields(S.Scenario) == set(RANDOM_SEED_KEYS)


def test_a_second_seed_changes_every_draw_of_the_model_error_set() -> None:
    """all and all-seed2 differ in their seed only; every continuous draw, the push and the
    sensor-noise seed of a trial change with it (the grids are balanced by the trial index,
    so their levels are the same by design)."""
    from mptc.campaigns import model_errors as me

    for task in ("go2-stand", "g1-walk"):
        c1, c2 = me.campaign(task, "all"), me.campaign(task, "all-seed2")
        assert c1["seed"] != c2["seed"]
        assert {k: v for k, v in c1.items() if k not in ("seed", "name")} == {
            k: v for k, v in c2.items() if k not in ("seed", "name")
        }
    a = load_campaign("model-errors-go2-stand-all")
    b = load_campaign("model-errors-go2-stand-all-seed2")
    kinds = {k: next(n for n in ("grid", "choice", "uniform", "normal", "magnitude")
                     if getattr(d, n, None) is not None)
             for k, d in a.spec.perturbations.items()}  # fmt: skip
    kinds["push"] = "uniform"  # its start, force and angle
    mptc = a.spec.variants[0]
    assert a.seeds(mptc, 0), "the noise arm gives the trial a sensor-noise seed"
    n = 8
    sa, sb = [a.sample(i) for i in range(n)], [b.sample(i) for i in range(n)]
    for k in sa[0]:
        key = k if k in kinds else k.rpartition(".")[0]  # a vector's column
        same = [x[k] == y[k] for x, y in zip(sa, sb, strict=True)]
        if kinds[key] == "grid":
            assert all(same), k
        elif kinds[key] == "choice":  # 3 values: equal now and then, not always
            assert not all(same), k
        else:
            assert not any(same), k
    for i in range(n):
        assert a.seeds(mptc, i) != b.seeds(mptc, i)
        assert a.seeds(mptc, i) == a.seeds(a.spec.variants[1], i)  # paired across variants
