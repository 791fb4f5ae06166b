"""docs/logs.md names every key a run writes (the keys are a contract other tools read)."""

from __future__ import annotations

from pathlib import Path

import pytest

from mptc.run import run

DOC = (Path(__file__).resolve().parents[1] / "docs" / "logs.md").read_text()


@pytest.mark.parametrize(
    "scenario", ["fixed-base-regulation", "talos-stand", "panda-wall", "panda-grab"]
)
def test_every_log_and_metrics_key_is_documented(scenario):
    res = run(scenario, progress=False, plots=False, overrides=["duration=0.05"])
    missing = [k for k in res.log if f"`{k}`" not in DOC]
    missing += [k for k in res.metrics if f"`{k}`" not in DOC]
    assert not missing, f"undocumented keys in docs/logs.md: {missing}"
