"""The campaign results stored in the repository (issue 18): every stored report.md is what
``mptc sweep report`` makes from the stored rows alone, each stored campaign's rows come from
one commit and build, and the README's model-error table is the one
``bench/model_errors_table.py`` makes from them."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import pytest

from mptc.sweep.report import load_folder, report_dir

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results"
FOLDERS = sorted(p.parent for p in RESULTS.rglob("results.parquet"))

pytest.importorskip("pyarrow")


def test_there_are_stored_campaigns():
    assert len(FOLDERS) >= 2


@pytest.mark.parametrize("folder", FOLDERS, ids=[str(p.relative_to(RESULTS)) for p in FOLDERS])
def test_stored_report_is_remade_from_the_stored_rows(folder: Path, tmp_path: Path) -> None:
    copy = tmp_path / folder.name
    copy.mkdir()
    for name in ("campaign.json", "results.parquet"):
        shutil.copy(folder / name, copy / name)
    report_dir(copy)
    assert (copy / "report.md").read_text() == (folder / "report.md").read_text()


@pytest.mark.parametrize("folder", FOLDERS, ids=[str(p.relative_to(RESULTS)) for p in FOLDERS])
def test_stored_rows_come_from_one_build(folder: Path) -> None:
    lc, rows = load_folder(folder)
    assert rows, folder
    keys = [k for k in rows[0] if k.startswith("fp:")]
    assert "fp:git_commit" in keys and "fp:kernel_variant" in keys
    for k in keys:
        assert len({r.get(k) for r in rows}) == 1, (folder, k)
    # and every trial of every variant, once
    ids = [r["id"] for r in rows]
    assert len(ids) == len(set(ids)) == lc.spec.trials * len(lc.spec.variants)


def test_readme_model_error_table_is_made_from_the_stored_rows():
    sys.path.insert(0, str(ROOT / "bench"))
    try:
        import model_errors_table as met
    finally:
        sys.path.pop(0)
    readme = (ROOT / "README.md").read_text()
    a, b = readme.index(met.BEGIN), readme.index(met.END)
    assert readme[a + len(met.BEGIN) : b].strip() == met.table().strip()
