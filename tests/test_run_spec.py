"""The resolved run specification and the shared real-number ranges (issue 21 item 9).

* The run reads the resolved spec only: the run loop and the metrics work with the spec's
  ``scenario`` (the schema object) replaced by one that fails on any use, and their modules
  do not import the schema or the loader (static check).
* The schema and the constructors take their ranges from one place (:mod:`mptc.reals`): for
  any value drawn, the scenario schema accepts it iff the constructor does (friction ``mu``,
  a contact's normal force range, ``torque_delay``, ``actuator_bandwidth``, ``simulator.dt``,
  a grab's ``pull_time``, a damping ratio).
"""

from __future__ import annotations

import ast
import dataclasses
import math
from functools import cache
from pathlib import Path

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from pydantic import ValidationError  # noqa: E402

from mptc import robots  # noqa: E402
from mptc.contacts import PointContact, SurfaceContact  # noqa: E402
from mptc.errors import (  # noqa: E402
    ConfigurationError,
    GainError,
    ModelError,
    ScenarioError,
    TaskReferenceError,
)
from mptc.gains import damping_from_ratio  # noqa: E402
from mptc.reals import FRICTION, TORQUE_DELAY, Real  # noqa: E402
from mptc.references import MinimumJerk  # noqa: E402
from mptc.run.loop import simulate  # noqa: E402
from mptc.run.metrics import run_metrics  # noqa: E402
from mptc.scenarios import loader  # noqa: E402
from mptc.scenarios import schema as S  # noqa: E402
from mptc.scenarios.spec import RunSettings, RunSpec, SensorNoiseSettings  # noqa: E402
from mptc.sim.actuators import Actuators  # noqa: E402
from mptc.sim.interaction import Grab  # noqa: E402
from mptc.sim.pinocchio_sim import PinocchioSimulator  # noqa: E402

SRC = Path(__file__).resolve().parents[1] / "src" / "mptc"

# ----------------------------------------------------------------------------- values
#: the edges of every range in mptc.reals, and what lies just beside them
EDGES = [0.0, -0.0, 1.0, 1e-300, -1e-300, 5e-324, 1.0 + 2**-52, 1.0 - 2**-53, -1.0]
reals = st.one_of(
    st.sampled_from(EDGES),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-2.0, max_value=2.0),
)


@cache
def _panda():
    return robots.load("panda")


def _accepts(make) -> bool:
    """Whether ``make()`` returns, False when it raises the typed error of a bad value."""
    try:
        make()
    except (ValidationError, ConfigurationError, GainError, ModelError, TaskReferenceError):
        return False
    return True


def _contact(**keys) -> dict:
    return {"frame": "panda_hand", "length": 0.2, "width": 0.1, **keys}


# ----------------------------------------------------------------------------- agreement
@given(mu=reals)
def test_friction_mu_schema_iff_contact(mu):
    schema = _accepts(lambda: S.ContactSpec.model_validate(_contact(mu=mu)))
    surface = _accepts(lambda: SurfaceContact(_panda(), "panda_hand", 0.2, 0.1, mu=mu))
    point = _accepts(lambda: PointContact(_panda(), "panda_hand", mu=mu))
    assert schema == surface == point == (math.isfinite(mu) and mu > 0)


@given(length=reals, width=reals)
def test_sole_size_schema_iff_contact(length, width):
    schema = _accepts(lambda: S.ContactSpec.model_validate(_contact(length=length, width=width)))
    contact = _accepts(lambda: SurfaceContact(_panda(), "panda_hand", length, width))
    assert schema == contact


@given(f_min=reals, f_max=reals)
def test_normal_force_range_schema_iff_contact(f_min, f_max):
    schema = _accepts(lambda: S.ContactSpec.model_validate(_contact(f_min=f_min, f_max=f_max)))
    contact = _accepts(
        lambda: SurfaceContact(_panda(), "panda_hand", 0.2, 0.1, f_min=f_min, f_max=f_max)
    )
    assert schema == contact


@given(delay=reals)
def test_torque_delay_schema_iff_actuators(delay):
    schema = _accepts(lambda: S.PlantSpec.model_validate({"torque_delay": delay}))
    actuators = _accepts(lambda: Actuators(1e-3, 1, delay=delay))
    assert schema == actuators == (math.isfinite(delay) and 0.0 <= delay <= 1.0)


@given(bandwidth=reals)
def test_actuator_bandwidth_schema_iff_actuators(bandwidth):
    schema = _accepts(lambda: S.PlantSpec.model_validate({"actuator_bandwidth": bandwidth}))
    actuators = _accepts(lambda: Actuators(1e-3, 1, bandwidth=bandwidth))
    assert schema == actuators


@given(dt=reals)
def test_time_step_schema_iff_simulator(dt):
    schema = _accepts(lambda: S.SimulatorSpec.model_validate({"dt": dt}))
    simulator = _accepts(lambda: PinocchioSimulator(_panda(), dt))
    assert schema == simulator == (math.isfinite(dt) and dt > 0)


@given(pull_time=reals)
def test_pull_time_schema_iff_grab(pull_time):
    spec = {"type": "grab", "name": "g", "start": 0.0, "end": 1.0, "frame": "panda_hand"}
    spec |= {"stiffness": 100.0, "pull": [0.0, 0.0, 0.0]}
    schema = _accepts(lambda: S.GrabSpec.model_validate({**spec, "pull_time": pull_time}))
    zero = np.zeros(3)
    grab = _accepts(lambda: Grab("g", 0.0, 1.0, "panda_hand", np.ones(3), zero, zero, pull_time))
    assert schema == grab


@given(duration=reals)
def test_min_jerk_duration_schema_iff_reference(duration):
    ref = {"type": "min_jerk", "goal": [0.0], "duration": duration}
    schema = _accepts(lambda: S.MinJerkRef.model_validate(ref))
    reference = _accepts(lambda: MinimumJerk(np.zeros(1), np.ones(1), 0.0, duration))
    assert schema == reference


@given(key=st.sampled_from(["q", "v", "base_position", "base_angular_velocity"]), std=reals)
def test_sensor_noise_schema_iff_settings(key, std):
    schema = _accepts(lambda: S.SensorNoiseSpec.model_validate({key: std}))
    settings = _accepts(lambda: SensorNoiseSettings(**{key: std}))
    assert schema == settings == (math.isfinite(std) and std >= 0)


@given(zeta=reals)
def test_damping_ratio_schema_iff_gains(zeta):
    task = {"name": "t", "type": "joint", "joints": ["j"], "K": 10.0, "damping_ratio": zeta}
    schema = _accepts(lambda: S.JointTaskSpec.model_validate(task))
    gains = _accepts(lambda: damping_from_ratio(np.eye(1), np.eye(1), zeta))
    assert schema == gains


# ----------------------------------------------------------------------------- today's gaps
def test_schema_refuses_a_friction_the_contact_refuses():
    """``contacts[i].mu`` was unbounded in the schema (the run failed only when the contact
    was built); now the file is refused on load, at the key."""
    sc = loader.parse_yaml(loader.read_text(loader.scenario_path("talos-stand")), "talos")
    sc["contacts"][0]["mu"] = 0.0
    with pytest.raises(ScenarioError, match=r"contacts\[0\]\.mu") as exc:
        loader.load(sc)
    assert "greater than 0" in str(exc.value)


def test_schema_refuses_a_force_range_the_contact_refuses():
    with pytest.raises(ValidationError, match="f_min < f_max"):
        S.ContactSpec.model_validate(_contact(f_min=100.0, f_max=50.0))
    with pytest.raises(ValidationError, match="greater than 0"):
        S.ContactSpec.model_validate(_contact(f_min=0.0, f_max=0.0))


def test_actuators_refuse_a_delay_the_schema_refuses():
    """``simulator.plant.torque_delay`` is capped at 1 s in the schema; the actuators took any
    delay >= 0 (a 5 s delay from Python kept 5000 commands)."""
    with pytest.raises(ConfigurationError, match=r"torque_delay must be .*<= 1 \[s\]"):
        Actuators(1e-3, 1, delay=5.0)
    with pytest.raises(ValidationError):
        S.PlantSpec.model_validate({"torque_delay": 5.0})


def test_real_messages_say_the_range_and_the_value():
    with pytest.raises(ConfigurationError, match=r"x must be a finite number >= 0 and <= 1 "):
        TORQUE_DELAY.check(float("nan"), "x")
    with pytest.raises(ConfigurationError, match=r"must be a number, got '1' \(str\)"):
        FRICTION.check("1", "mu")
    with pytest.raises(ConfigurationError, match="must be a number"):
        FRICTION.check(True, "mu")
    assert Real(gt=0.0, unit="m").describe() == "a finite number > 0 [m]"
    assert FRICTION.check(np.float64(0.5), "mu") == 0.5


# ----------------------------------------------------------------------------- the run
class _NoSchema:
    """Stands for the schema object: any use of it fails the test."""

    def __getattr__(self, name: str):
        raise AssertionError(f"the run read scenario.{name}; it must read the resolved spec")


def test_run_reads_the_resolved_spec_not_the_schema():
    """simulate and run_metrics (with a decoupling check and its twin run) give the same
    numbers when the spec's schema object is unusable."""
    scenario, file = loader.load("fixed-base-regulation", ["duration=1.2", "log_every=2"])
    built = loader.build(scenario, file)
    assert isinstance(built, RunSpec)
    blind = dataclasses.replace(built, scenario=_NoSchema())
    log = simulate(blind, progress=False)
    twins = {}
    for event in ("kick_A", "move_B"):
        twin = loader.build(scenario, file, without_event=event)
        twins[event] = simulate(dataclasses.replace(twin, scenario=_NoSchema()), progress=False)
    m = run_metrics(blind, log, twins)
    assert m["scenario"] == "fixed-base-regulation"
    assert [c["event"] for c in m["decoupling"]] == ["kick_A"]  # move_B is after the end
    assert len(log["t"]) == 1200 // 2 + 1


def test_spec_settings_are_resolved():
    noise = "simulator.sensor_noise={q: 0.001, seed: 3}"
    scenario, file = loader.load("fixed-base-regulation", ["duration=0.5", "log_every=4", noise])
    built = loader.build(scenario, file)
    assert built.settings == RunSettings(
        name="fixed-base-regulation",
        robot_label="talos_left_leg",
        duration=0.5,
        dt=0.001,
        log_every=4,
        fall_height=0.0,
        sensor_noise=SensorNoiseSettings(q=0.001, seed=3),
    )
    assert built.settings.n_steps == 500
    assert [(c.event, c.joints[0], c.event_at) for c in built.checks] == [
        ("kick_A", "leg_left_4_joint", 1.0),
        ("move_B", "leg_left_1_joint", 2.0),
    ]
    with pytest.raises(dataclasses.FrozenInstanceError):
        built.settings = built.settings  # type: ignore[misc]


#: the modules of the run that must not read the file format
RUN_MODULES = [
    "run/loop.py",
    "run/metrics.py",
    "run/recorders.py",
    "run/sensing.py",
    "run/interaction.py",
    "run/push.py",
    "metrics.py",
    "gains.py",
    "loop_stability.py",
]
SCHEMA_MODULES = {"mptc.scenarios.schema", "mptc.scenarios.loader"}
#: modules that call the loader (so may import it) and pass the schema object on to it,
#: never reading it: module -> the functions checked (None: all of it)
LOADER_CALLERS = {"run/api.py": None, "cli.py": "_cmd_check"}


def _schema_reads(tree: ast.AST) -> list[str]:
    """Where ``tree`` reads the schema object: an attribute of ``scenario`` / ``sc`` (what
    loader.load returns), or ``X.scenario`` (the spec's copy) other than passed on to
    RunResult (reports echo it) or the CLI's own ``args.scenario``."""
    passed_on = {
        id(arg)
        for call in ast.walk(tree)
        if isinstance(call, ast.Call) and getattr(call.func, "id", None) == "RunResult"
        for arg in call.args
    }
    bad = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Attribute):
            continue
        owner = node.value.id if isinstance(node.value, ast.Name) else None
        if owner in {"scenario", "sc"}:
            bad.append(f"{node.lineno}: {owner}.{node.attr}")
        elif node.attr == "scenario" and owner != "args" and id(node) not in passed_on:
            bad.append(f"{node.lineno}: .scenario")
    return bad


@pytest.mark.parametrize("module", RUN_MODULES)
def test_run_modules_do_not_import_or_read_the_schema(module):
    tree = ast.parse((SRC / module).read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            assert not {a.name for a in node.names} & SCHEMA_MODULES, module
        elif isinstance(node, ast.ImportFrom):
            names = {f"{node.module}.{a.name}" for a in node.names} | {node.module or ""}
            assert not names & SCHEMA_MODULES, f"{module} imports {names & SCHEMA_MODULES}"
    assert _schema_reads(tree) == [], module


@pytest.mark.parametrize("module", sorted(LOADER_CALLERS))
def test_loader_callers_pass_the_schema_on_unread(module):
    """api.run (with its push_test sweep) and ``mptc check`` take what they need from the
    spec: the schema object only goes back to the loader."""
    tree = ast.parse((SRC / module).read_text())
    function = LOADER_CALLERS[module]
    if function is not None:
        (tree,) = [n for n in ast.walk(tree) if getattr(n, "name", None) == function]
    assert _schema_reads(tree) == [], module


class _Opaque(_NoSchema):
    """What the patched loader.load returns: the schema object, usable by the loader only."""

    def __init__(self, real) -> None:
        self.__dict__["real"] = real


@pytest.fixture
def blind_loader(monkeypatch):
    """loader.load returns an unreadable schema object, loader.build takes it and returns a
    spec whose ``scenario`` is unreadable: any read of the schema after the loader fails."""
    load, build = loader.load, loader.build

    def blind_load(*args, **kwargs):
        scenario, file = load(*args, **kwargs)
        return _Opaque(scenario), file

    def blind_build(scenario, *args, **kwargs):
        real = scenario.real if isinstance(scenario, _Opaque) else scenario
        return dataclasses.replace(build(real, *args, **kwargs), scenario=_NoSchema())

    monkeypatch.setattr(loader, "load", blind_load)
    monkeypatch.setattr(loader, "build", blind_build)


def test_check_reads_the_resolved_spec_not_the_schema(blind_loader, capsys):
    """``mptc check``'s summary line, the per-task estimate (gains.scenario_stability) and
    the closed loop (its settling time) read the spec only."""
    from mptc.cli import main

    assert main(["check", "fixed-base-regulation", "--set", "duration=0.2"]) == 0
    out = capsys.readouterr().out
    assert "ok -- fixed-base-regulation: robot talos_left_leg" in out
    assert "pinocchio simulator, 0.2 s" in out
    assert "closed loop linearised at t = 0.2 s" in out


def test_push_sweep_reads_the_resolved_spec_not_the_schema(blind_loader):
    """api.run's push_test sweep takes the push from the spec and rebuilds each trial."""
    from mptc.run.api import run

    sets = ["duration=0.05", "push_test.at=0.01", "push_test.duration=0.01"]
    sets += ["push_test.impulses=[1, 2]", "push_test.directions=[[0, 2, 0]]"]
    m = run("talos-push", progress=False, plots=False, overrides=sets).metrics
    assert [(t["impulse_Ns"], t["direction"]) for t in m["push_trials"]] == [
        (1.0, [0.0, 1.0, 0.0]),
        (2.0, [0.0, 1.0, 0.0]),
    ]
    assert m["largest_survived_push_Ns"] == 2.0


def test_spec_push_test_is_resolved():
    scenario, file = loader.load("talos-push", ["duration=1.5"])
    push = loader.build(scenario, file).push_test
    assert push is not None and push.directions == ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    assert push.impulses[:2] == (10.0, 20.0)
    force = push.force(10.0, push.directions[1])
    np.testing.assert_allclose(force, [0.0, 10.0 / push.duration, 0.0], rtol=1e-12, atol=1e-12)


def test_cli_installs_its_warning_format_once(monkeypatch):
    """Each ``mptc.cli.main()`` call wrapped ``warnings.formatwarning`` again: after ~1000
    calls in one process (the CLI fuzz tests) any warning raised a RecursionError."""
    import warnings

    from mptc import cli

    monkeypatch.setattr(warnings, "formatwarning", warnings.formatwarning)
    cli._short_stability_warnings()
    first = warnings.formatwarning
    for _ in range(3):
        cli._short_stability_warnings()
    assert warnings.formatwarning is first
    assert "UserWarning: x" in warnings.formatwarning("x", UserWarning, "f.py", 1, "")


def test_the_spec_module_needs_no_schema():
    """The resolved spec is plain dataclasses: importing it loads neither the schema nor
    pydantic (the ``cli`` extra)."""
    import subprocess
    import sys

    code = (
        "import sys, mptc.scenarios.spec; "
        "bad = [m for m in sys.modules if m == 'mptc.scenarios.schema' or m == 'pydantic']; "
        "assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
