"""mptc.run_scenario / mptc.load_run: runs from Python (issue 14 item 3)."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

import mptc
from mptc.errors import ConfigurationError, ScenarioError
from mptc.scenarios import loader


def _scenario_dict(name: str = "fixed-base-conflicting") -> dict:
    return yaml.safe_load(loader.scenario_path(name).read_text(encoding="utf-8"))


def test_run_scenario_by_name_with_dict_overrides_writes_a_run_that_load_run_reads(tmp_path):
    res = mptc.run_scenario(
        "fixed-base-conflicting", {"duration": 0.2, "simulator.dt": 0.001}, out=tmp_path / "r"
    )
    assert res.metrics["duration_s"] == pytest.approx(0.2)
    assert res.log["t"][1] - res.log["t"][0] == pytest.approx(0.001)
    rec = mptc.load_run(tmp_path / "r")
    metrics, log = rec  # a tuple too
    assert rec.metrics == metrics and metrics["run_id"] == res.metrics["run_id"]
    np.testing.assert_array_equal(log["tau_cmd"], res.log["tau_cmd"])


def test_run_scenario_from_a_dict_equals_the_file():
    a = mptc.run_scenario("fixed-base-conflicting", ["duration=0.1"], plots=False)
    b = mptc.run_scenario(_scenario_dict(), {"duration": 0.1}, plots=False)
    np.testing.assert_array_equal(a.log["tau_cmd"], b.log["tau_cmd"])
    np.testing.assert_array_equal(a.log["q"], b.log["q"])


def test_run_scenario_dict_errors_name_the_key():
    d = _scenario_dict()
    d["tasks"][0]["K"] = -1.0
    with pytest.raises(ScenarioError, match=r"<dict>.*tasks") as exc:
        mptc.run_scenario(d)
    assert "K" in str(exc.value)
    with pytest.raises(ScenarioError, match="mapping"):
        loader.load([1, 2])  # type: ignore[arg-type]


def test_the_dict_is_not_modified_by_overrides():
    d = _scenario_dict()
    before = yaml.safe_dump(d)
    mptc.run_scenario(d, {"duration": 0.05, "tasks.0.K": 10.0}, plots=False)
    assert yaml.safe_dump(d) == before


def test_load_run_of_a_missing_folder_says_so(tmp_path):
    with pytest.raises(ConfigurationError, match="no such folder"):
        mptc.load_run(tmp_path / "nothing")


def test_a_run_that_diverges_before_its_first_row_writes_its_files(tmp_path):
    """A plant torque offset of 1e300 diverges on the first tick (issue 19): the run is
    reported as diverged at 0 s with no log rows, its folder written and readable."""
    from mptc import load_run, run_scenario

    out = tmp_path / "run"
    res = run_scenario(
        "fixed-base-conflicting",
        {"simulator.plant.torque_offset": 1e300, "duration": 0.05},
        out=out,
        plots=True,
    )
    m = res.metrics
    assert m["diverged"] is True and m["diverged_at_s"] == 0.0 and m["interrupted"] is False
    assert res.log["t"].size == 0
    back = load_run(out)
    assert back.metrics["diverged"] is True and back.metrics["run_id"] == m["run_id"]
