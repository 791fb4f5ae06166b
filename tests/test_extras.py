"""The lean core and its extras: a missing optional package raises MissingExtraError naming
the extra that brings it; `import mptc` imports none of them; the controller runs for a URDF
with every optional package blocked.

Missing packages are simulated in a subprocess with ``sys.modules[name] = None`` (what
Python does for a package that is not there: the import raises ModuleNotFoundError).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from mptc import extras, robots
from mptc.errors import MissingExtraError, MptcError

DATA = Path(__file__).parent / "data"
URDF = str(DATA / "mixed_joints.urdf")
#: import names of every optional package
OPTIONAL = sorted({p.module for pkgs in extras.EXTRAS.values() for p in pkgs})


def run_blocked(blocked: list[str], code: str) -> subprocess.CompletedProcess:
    """Run ``code`` in a fresh interpreter in which the ``blocked`` packages are missing."""
    prelude = f"import sys\nfor _m in {blocked!r}:\n    sys.modules[_m] = None\n"
    env = {k: v for k, v in os.environ.items() if k != "MPTC_KERNEL"}
    return subprocess.run(
        [sys.executable, "-c", prelude + code], capture_output=True, text=True, env=env
    )


def test_missing_extra_error_is_an_import_error_and_an_mptc_error():
    exc = MissingExtraError("MuJoCo", "sim")
    assert isinstance(exc, ImportError) and isinstance(exc, MptcError)
    assert str(exc) == "MuJoCo is not installed: pip install 'mptc[sim]'"
    assert (exc.package, exc.extra) == ("MuJoCo", "sim")


def test_needs_turns_only_the_extras_own_packages_into_missing_extra_error():
    with pytest.raises(
        MissingExtraError, match=r"MuJoCo is not installed: pip install 'mptc\[sim\]'"
    ):
        with extras.needs("sim"):
            raise ModuleNotFoundError("No module named 'mujoco'", name="mujoco")
    # a package of another extra, or a broken install, is not reported as this extra
    for exc in (
        ModuleNotFoundError("No module named 'yaml'", name="yaml"),
        ImportError("libGL.so.1: cannot open shared object file", name="mujoco"),
    ):
        with pytest.raises(type(exc)) as info:
            with extras.needs("sim"):
                raise exc
        assert not isinstance(info.value, MissingExtraError)


def test_needs_names_the_larger_extra_that_includes_a_smaller_one():
    with pytest.raises(MissingExtraError, match=r"mptc\[video\]") as info:
        with extras.needs("video"):
            raise MissingExtraError("MuJoCo", "sim")
    assert info.value.extra == "video"
    with pytest.raises(MissingExtraError, match=r"mptc\[cli\]"):
        with extras.needs("sim"):  # sim does not include cli: unchanged
            raise MissingExtraError("PyYAML", "cli")


def test_import_mptc_imports_no_optional_package():
    code = f"import json, mptc; print(json.dumps([m for m in {OPTIONAL!r} if m in sys.modules]))"
    out = run_blocked([], code)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout) == []


@pytest.mark.parametrize(
    ("blocked", "code", "message"),
    [
        (["mujoco"], "import mptc.sim.mujoco_sim", "MuJoCo is not installed: pip install 'mptc[sim]'"),
        (["av"], "from mptc.video import VideoRecorder; VideoRecorder(None, None, 'x.mp4')",
         "PyAV is not installed: pip install 'mptc[video]'"),
        (["PIL"], "from mptc.video import VideoRecorder; VideoRecorder(None, None, 'x.mp4')",
         "Pillow is not installed: pip install 'mptc[video]'"),
        (["mujoco"], "from mptc.video import VideoRecorder; VideoRecorder(None, None, 'x.mp4')",
         "MuJoCo is not installed: pip install 'mptc[video]'"),
        (["matplotlib"], "import mptc.plots", "matplotlib is not installed: pip install 'mptc[cli]'"),
        (["yaml"], "from mptc.scenarios import loader", "PyYAML is not installed: pip install 'mptc[cli]'"),
        (["pydantic"], "from mptc.scenarios import loader", "pydantic is not installed: pip install 'mptc[cli]'"),
        (["tqdm"], "import mptc.run", "tqdm is not installed: pip install 'mptc[cli]'"),
        (["pyarrow"], "from mptc.sweep.store import TrialStore; TrialStore('.').write_parquet()",
         "pyarrow is not installed: pip install 'mptc[sweep]'"),
        (["proxsuite"],
         f"from mptc import RobotModel; from mptc.solvers import QPSolver\n"
         f"QPSolver(RobotModel.from_urdf({URDF!r}), [], backend='proxqp')",
         "is not installed: pip install 'mptc[proxqp]'"),
    ],
)  # fmt: skip
def test_a_missing_package_names_its_extra(blocked, code, message, tmp_path):
    code = f"import os; os.chdir({str(tmp_path)!r})\n" + code
    wrapped = (
        "from mptc.errors import MissingExtraError\n"
        f"try:\n    exec({code!r})\n"
        "except MissingExtraError as exc:\n    print('MissingExtraError:', exc)\n"
        "else:\n    print('no error')\n"
    )
    out = run_blocked(blocked, wrapped)
    assert out.returncode == 0, out.stderr
    assert "MissingExtraError:" in out.stdout and message in out.stdout, out.stdout


def test_the_cli_names_the_extra_and_exits_2():
    out = run_blocked(
        ["pydantic"], "from mptc.cli import main; sys.exit(main(['run', 'fixed-base-conflicting']))"
    )
    assert out.returncode == 2
    assert "mptc: error: pydantic is not installed: pip install 'mptc[cli]'" in out.stderr
    assert "Traceback" not in out.stderr


def test_missing_robot_data_names_the_robots_extra(monkeypatch, tmp_path):
    monkeypatch.delenv("EXAMPLE_ROBOT_DATA_DIR", raising=False)
    monkeypatch.setattr(sys, "path", [p for p in sys.path if "site-packages" not in p])
    monkeypatch.setattr(sys, "prefix", str(tmp_path))
    robots.robots_dir.cache_clear()
    try:
        with pytest.raises(MissingExtraError, match=r"pip install 'mptc\[robots\]'") as info:
            robots.load("panda")
        assert info.value.package == "example-robot-data"
        assert extras.missing("robots") == ["example-robot-data"]
    finally:
        robots.robots_dir.cache_clear()


def test_the_core_controls_a_urdf_robot_with_every_optional_package_blocked():
    """Controller.compute (pinv and the daqp QP) and a closed loop with the Pinocchio
    simulator, for a URDF of the tests, in a process where no optional package exists."""
    code = f"""
import numpy as np
import mptc
from mptc import CartesianTask, Controller, JointTask, MPTCLaw, RobotModel, TaskStack
from mptc.solvers import QPSolver

model = RobotModel.from_urdf({URDF!r})
stack = TaskStack(model, weighting="pwow")
stack.add(CartesianTask(model, "tool", axes=["x", "y", "z"]), MPTCLaw(K=400, D=40))
stack.add(JointTask(model, model.joint_names), MPTCLaw(K=20, D=2), weight=0.1)
v = np.linspace(-1.0, 1.0, model.nv)
tau = Controller(stack).compute(model.q_reference, v, t=0.0).tau
assert tau.shape == (model.nv,) and np.isfinite(tau).all() and np.abs(tau).max() > 0, tau
qp = Controller(stack, QPSolver(model, []))  # daqp, in the core; no second backend here
tau_qp = qp.compute(model.q_reference, v, t=0.0).tau
assert np.allclose(tau_qp, tau, atol=1e-6), (tau_qp, tau)
assert qp.solver.fallback is None
# a closed loop with the library's Pinocchio simulator: the regulation error decreases
from mptc.sim.pinocchio_sim import PinocchioSimulator
ctrl = Controller(stack)
sim = PinocchioSimulator(model, dt=1e-3, integrator="semi_implicit_euler")
sim.reset(model.q_reference, v)
for _ in range(300):
    q, vv = sim.state()
    sim.step(ctrl.compute(q, vv, sim.time).tau)
assert np.isfinite(sim.state()[1]).all() and np.linalg.norm(sim.state()[1]) < np.linalg.norm(v)
print("ok", [m for m in {OPTIONAL!r} if sys.modules.get(m) is not None])
"""
    out = run_blocked(OPTIONAL, code)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["ok", "[]"]


def test_the_extras_match_pyproject_and_the_readme_commands_match_ci():
    root = Path(__file__).resolve().parents[1]
    opt = tomllib.loads((root / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    assert set(extras.EXTRAS) == set(opt) - {"all", "test"}
    for name, reqs in opt.items():
        own = [r for r in reqs if not r.startswith("mptc[")]
        pulled = {x for r in reqs if r.startswith("mptc[") for x in r[5:-1].split(",")}
        if name in extras.EXTRAS:
            assert len(own) == len(extras.EXTRAS[name]) + (name == "robots"), name
            assert pulled == set(extras.INCLUDES.get(name, ())), name
    assert {x for x in opt["all"][0][5:-1].split(",")} == set(extras.EXTRAS)
    assert "mptc[all]" in opt["test"]
    readme = (root / "README.md").read_text()
    assert "pip install '.[all]' && mptc run fixed-base-conflicting" in readme
    assert "pip install '.[test]' && python -m pytest" in readme
    ci = (root / ".ci" / "run").read_text()
    assert "pip install --quiet -e '.[test]'" in ci and "\npython -m pytest -q\n" in ci
    assert ".ci/core_check.py tests/data/mixed_joints.urdf" in ci
