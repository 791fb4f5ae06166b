"""Release hygiene: importing mptc changes no environment variable; version and licence."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import mptc

ROOT = Path(__file__).resolve().parents[1]


def test_import_has_no_side_effect_on_the_environment():
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY")}
    code = "import os; b = dict(os.environ); import mptc; assert dict(os.environ) == b, 'env'"
    subprocess.run([sys.executable, "-c", code], env=env, check=True)


def test_version_and_licence():
    out = subprocess.run(
        [sys.executable, "-m", "mptc.cli", "--version"], capture_output=True, text=True
    )
    assert out.stdout.strip() == f"mptc {mptc.__version__}"
    assert "BSD 3-Clause" in (ROOT / "LICENSE").read_text()
    assert mptc.__version__ in (ROOT / "CHANGELOG.md").read_text()
