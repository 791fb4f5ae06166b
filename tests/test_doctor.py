"""`mptc doctor` and the compiled kernel's status: which path runs, why, and the build flags."""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys

import pytest

import mptc
from mptc import extras, kernel


def doctor(env_extra: dict[str, str] | None = None, blocked: tuple[str, ...] = ()) -> str:
    env = {k: v for k, v in os.environ.items() if k != "MPTC_KERNEL"} | (env_extra or {})
    code = (
        f"import sys\nfor m in {list(blocked)!r}:\n    sys.modules[m] = None\n"
        "from mptc.cli import main\nsys.exit(main(['doctor']))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_version_is_0_2_0():
    assert mptc.__version__ == "0.2.0"
    out = subprocess.run(
        [sys.executable, "-m", "mptc.cli", "--version"], capture_output=True, text=True
    )
    assert out.stdout.strip() == "mptc 0.2.0"


def test_doctor_reports_versions_kernel_and_extras():
    text = doctor()
    assert text.startswith(f"mptc {mptc.__version__} (")
    assert f"Python {sys.version.split()[0]}" in text
    core = re.search(r"^core: (.*)$", text, re.M)
    assert core is not None
    for name in ("pinocchio", "numpy", "scipy", "daqp"):
        assert re.search(rf"\b{name} \d+\.\d+", core.group(1)), core.group(1)
    st = kernel.status()
    line = next(x for x in text.splitlines() if x.startswith("compiled kernel:"))
    if st.available:
        assert line == (
            f"compiled kernel: in use; variant {st.variant} ({st.variant_reason}); "
            f"build flags: {st.build_flags}"
        )
        assert st.variant in ("portable", "v3", "native") and st.variant_reason
    else:
        assert "numpy path" in line and st.reason in line
    for name in extras.EXTRAS:  # the test extra pulls in every other one
        assert re.search(rf"^  {name}\s+installed  -- ", text, re.M), name


def test_doctor_names_missing_extras_with_the_pip_command():
    text = doctor(blocked=("mujoco", "pyarrow"))
    assert "  sim     missing MuJoCo: pip install 'mptc[sim]'" in text
    assert re.search(r"^  video\s+missing MuJoCo: pip install 'mptc\[video\]'", text, re.M)
    assert re.search(r"^  sweep\s+missing pyarrow: pip install 'mptc\[sweep\]'", text, re.M)
    assert re.search(r"^  cli\s+installed", text, re.M)


@pytest.mark.skipif(not kernel.available(), reason="compiled kernel not built")
def test_doctor_says_why_the_kernel_is_not_used():
    assert "built, but disabled by MPTC_KERNEL=0 (numpy path)" in doctor({"MPTC_KERNEL": "0"})
    was = kernel.status()
    before = kernel.use_kernel(False)
    try:
        st = kernel.status()
        assert (st.available, st.in_use) == (True, False)
        assert (
            st.reason
            == "built, but the default backend is numpy (mptc.backends.set_default) (numpy path)"
        )
        kernel.use_kernel(True)
        assert kernel.status().reason == "in use"
    finally:
        kernel.use_kernel(before)
    assert kernel.status().in_use == was.in_use


@pytest.mark.skipif(not kernel.available(), reason="compiled kernel not built")
def test_the_kernel_records_its_build_flags():
    from mptc import _kernel

    assert kernel.compiled_module().build_flags() == kernel.status().build_flags
    # setup.py: -O3 -DNDEBUG, then the target: portable by default, -march=native on request
    flags = _kernel.build_flags()
    assert flags.startswith("-O3 -DNDEBUG")
    target = flags.removeprefix("-O3 -DNDEBUG").split()
    assert target in (
        [],
        ["-march=native"],
        ["-mtune=generic"],
        ["-march=x86-64-v2", "-mtune=generic"],
    )
    assert _kernel.variant == ("native" if target == ["-march=native"] else "portable")


def test_doctor_names_the_forced_variant():
    text = doctor({"MPTC_KERNEL_VARIANT": "portable"})
    line = next(x for x in text.splitlines() if x.startswith("compiled kernel:"))
    if kernel.available() and kernel.status().variant != "native":
        assert "variant portable (forced by MPTC_KERNEL_VARIANT=portable)" in line
        assert "-march=x86-64-v3" not in line


@pytest.mark.skipif(
    importlib.util.find_spec("mptc._kernel_v3") is None, reason="no x86-64-v3 variant built"
)
def test_the_v3_variant_records_its_build_flags():
    from mptc import _kernel, _kernel_v3

    assert _kernel_v3.variant == "v3" and _kernel_v3.source_sha256 == _kernel.source_sha256
    assert _kernel_v3.build_flags() == "-O3 -DNDEBUG -march=x86-64-v3 -mtune=generic"


def test_a_kernel_that_is_not_built_is_reported_with_the_reason():
    code = (
        "import sys\nsys.modules['mptc._kernel'] = None\n"
        "from mptc import kernel\nst = kernel.status()\n"
        "print(st.available, st.in_use, st.build_flags == '')\nprint(st.reason)"
    )
    env = {k: v for k, v in os.environ.items() if k != "MPTC_KERNEL"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert out.returncode == 0, out.stderr
    first, reason = out.stdout.splitlines()
    assert first == "False False True"
    assert reason.startswith("not built: mptc was installed without its compiled kernel")
