"""CI: the lean core install (``pip install .``, no extras) controls a user's URDF robot.

Run with the interpreter of a fresh virtual environment that holds only ``pip install .``
(PYTHONPATH unset, so mptc comes from that environment and not from the source tree)::

    VENV/bin/python .ci/core_check.py tests/data/mixed_joints.urdf

Checks: ``import mptc``, a RobotModel from the URDF, a Controller (Cartesian + joint task,
PWOW) and ``compute`` give finite torques; no optional package is importable (so nothing
above needed one) and the built-in robots and the MuJoCo simulator raise MissingExtraError
naming their extra; the compiled kernel is built and in use, not ``-march=native``, and
both of its variants -- the portable ``mptc._kernel`` and, on x86-64, ``mptc._kernel_v3``
(x86-64-v3) -- are installed, built from the same source, and contain no AVX-512
instruction (objdump).
"""

from __future__ import annotations

import importlib
import importlib.metadata
import importlib.util
import platform
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

import mptc
from mptc import CartesianTask, Controller, JointTask, MPTCLaw, RobotModel, TaskStack, kernel
from mptc.errors import MissingExtraError

#: import names of every optional package (the extras of pyproject.toml)
OPTIONAL = ("mujoco", "av", "PIL", "example_robot_data", "matplotlib", "yaml", "pydantic",
            "tqdm", "qpsolvers", "proxsuite", "pyarrow", "distributed")  # fmt: skip
#: AVX-512 operands: zmm registers and opmask registers k0-k7
AVX512 = re.compile(r"%zmm\d|%k[0-7]\b")


def check_controller(urdf: str) -> None:
    model = RobotModel.from_urdf(urdf)
    stack = TaskStack(model, weighting="pwow")
    tip = model.model.frames[model.model.nframes - 1].name
    stack.add(CartesianTask(model, tip, axes=["x", "y", "z"]), MPTCLaw(K=400, D=40))
    stack.add(JointTask(model, model.joint_names, name="posture"), MPTCLaw(K=20, D=2), weight=0.1)
    ctrl = Controller(stack)
    rng = np.random.default_rng(0)
    for _ in range(20):
        v = rng.normal(0.0, 0.5, model.nv)
        res = ctrl.compute(model.q_reference, v, t=0.0)
        assert res.tau.shape == (model.nv,) and np.isfinite(res.tau).all(), res.tau
    print(f"Controller.compute on {urdf} ({model.nv} dof): finite torques {np.round(res.tau, 3)}")


def check_no_extras() -> None:
    present = [m for m in OPTIONAL if importlib.util.find_spec(m) is not None]
    assert not present, f"optional packages installed with the core: {present}"
    try:
        importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pass
    else:
        raise AssertionError("example-robot-data is installed with the core")
    for what, call, extra in (
        ("mptc.robots.load('panda')", lambda: mptc.robots.load("panda"), "robots"),
        ("mptc.sim.mujoco_sim", lambda: importlib.import_module("mptc.sim.mujoco_sim"), "sim"),
        ("mptc.scenarios.loader", lambda: importlib.import_module("mptc.scenarios.loader"), "cli"),
    ):
        try:
            call()
        except MissingExtraError as exc:
            assert f"pip install 'mptc[{extra}]'" in str(exc), exc
            print(f"{what}: {exc}")
        else:
            raise AssertionError(f"{what} worked without the {extra} extra")
    print(f"none of {', '.join(OPTIONAL)} is importable; example-robot-data is not installed")


def check_kernel() -> None:
    st = kernel.status()
    assert st.in_use, f"compiled kernel not in use: {st.reason}"
    assert "-march=native" not in st.build_flags, st.build_flags
    objdump = shutil.which("objdump")
    assert objdump, "objdump (binutils) is needed for the instruction-set check"
    names = ["mptc._kernel"]
    if platform.machine().lower() in ("x86_64", "amd64"):
        names.append("mptc._kernel_v3")
    expected = {"mptc._kernel": "-march=x86-64-v2", "mptc._kernel_v3": "-march=x86-64-v3"}
    sha = None
    for name in names:
        so = importlib.util.find_spec(name)
        assert so is not None and so.origin is not None, f"{name} is not installed"
        mod = importlib.import_module(name)
        if platform.machine().lower() in ("x86_64", "amd64"):
            assert expected[name] in mod.build_flags(), (name, mod.build_flags())
        assert sha is None or mod.source_sha256 == sha, f"{name} built from another source"
        sha = mod.source_sha256
        asm = subprocess.run([objdump, "-d", so.origin], capture_output=True, text=True, check=True)
        hits = [line for line in asm.stdout.splitlines() if AVX512.search(line)]
        assert not hits, f"{len(hits)} AVX-512 instructions in {so.origin}, e.g. {hits[:3]}"
        print(f"{name}: flags '{mod.build_flags()}', no AVX-512 instruction")
    print(f"compiled kernel in use: variant {st.variant} ({st.variant_reason})")


def main(urdf: str) -> None:
    here = Path(mptc.__file__).resolve()
    assert "site-packages" in here.parts, f"mptc imported from {here}, not from the install"
    check_controller(urdf)
    check_no_extras()
    check_kernel()
    print(f"core install of mptc {mptc.__version__}: ok")


if __name__ == "__main__":
    main(sys.argv[1])
