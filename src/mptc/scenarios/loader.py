"""Read a scenario file and build the objects of one run from it.

``load(name_or_path, overrides)`` reads the YAML, applies ``--set`` overrides and validates
it against :mod:`mptc.scenarios.schema`, raising :class:`~mptc.errors.ScenarioError` that
names the file, the key path and what was expected. ``build(scenario, ...)`` calls one
builder per section, in this order (each raises ScenarioError naming its key):

* :mod:`~mptc.scenarios.build_robot` -- ``robot`` (parsed once), ``initial_state``
* :mod:`~mptc.scenarios.build_walking` -- ``walking`` (a :class:`~mptc.walking.walk.Walk`)
* :mod:`~mptc.scenarios.build_tasks` -- ``tasks`` (references, laws, weights) -> TaskStack
* :mod:`~mptc.scenarios.build_events` -- ``events``, ``decoupling_checks`` -> EventSchedule
* :mod:`~mptc.scenarios.build_contacts` -- ``contacts`` (walking activation schedules)
* :mod:`~mptc.scenarios.build_solver` -- ``solver`` -> Controller | QPController
* :mod:`~mptc.scenarios.build_simulator` -- ``simulator`` (a copy of the robot model)

Everything is built fresh, so twin runs share no state.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from pydantic import ValidationError

from mptc.errors import ScenarioError
from mptc.model import RobotModel
from mptc.scenarios import schema as S
from mptc.scenarios.build_contacts import build_contacts, contacts_from
from mptc.scenarios.build_events import build_events
from mptc.scenarios.build_robot import build_initial_state, build_robot
from mptc.scenarios.build_simulator import build_simulator
from mptc.scenarios.build_solver import build_controller
from mptc.scenarios.build_tasks import (
    CONTROLLERS,
    build_stack,
    controller_kind,
    expand_joints,
    vector_reference,
)
from mptc.scenarios.build_walking import build_walk
from mptc.sim.events import EventSchedule
from mptc.stack import TaskStack
from mptc.walking.walk import Walk

__all__ = [
    "CONTROLLERS",
    "Built",
    "Walk",
    "build",
    "builtin_names",
    "contacts_from",
    "expand_joints",
    "load",
    "scenario_path",
    "vector_reference",
]


def builtin_names() -> list[str]:
    """Names of the built-in scenarios (files in this package)."""
    folder = resources.files("mptc.scenarios")
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml"))


def scenario_path(name_or_path: str) -> Path:
    """The file of a built-in scenario name, or ``name_or_path`` itself if it is a file."""
    if name_or_path in builtin_names():
        return Path(str(resources.files("mptc.scenarios").joinpath(f"{name_or_path}.yaml")))
    p = Path(name_or_path)
    if p.is_file():
        return p
    raise ScenarioError(
        f"no scenario {name_or_path!r}: give a built-in name ({', '.join(builtin_names())}) "
        "or the path of a scenario file"
    )


def load(name_or_path: str, overrides: list[str] | None = None) -> tuple[S.Scenario, str]:
    """Validate a scenario file; returns (scenario, file path as text).

    ``overrides``: ``"dotted.key=value"`` strings applied before validation, the value read as
    YAML (e.g. ``"simulator.plant.mass_scale=1.1"``, ``"tasks.0.K=[100, 100, 100]"``).
    """
    path = scenario_path(name_or_path)
    try:
        raw = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ScenarioError(f"not valid YAML: {exc}", str(path)) from None
    if not isinstance(raw, dict):
        raise ScenarioError("a scenario file must be a mapping of keys to values", str(path))
    for item in overrides or []:
        _override(raw, item, str(path))
    try:
        return S.Scenario.model_validate(raw), str(path)
    except ValidationError as exc:
        # an unknown key explains the other errors it causes (a misspelt required key): first
        errs = sorted(exc.errors(), key=lambda e: e["type"] != "extra_forbidden")
        err = errs[0]
        key = ".".join(str(p) for p in err["loc"])
        if err["type"] == "extra_forbidden":
            msg = f"unknown key '{err['loc'][-1]}'; see docs/scenarios.md for the valid keys"
        else:
            msg = f"{err['msg']} (got {err.get('input')!r})"
        raise ScenarioError(msg, str(path), key) from None


def _override(raw: dict, item: str, file: str) -> None:
    key, sep, text = item.partition("=")
    if not sep or not key.strip():
        raise ScenarioError(f"an override must look like key.path=value, got {item!r}", file)
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ScenarioError(f"override value is not valid YAML: {exc}", file, key) from None
    parts = key.strip().split(".")
    node: object = raw
    for i, p in enumerate(parts[:-1]):
        if isinstance(node, list) and p.isdigit() and int(p) < len(node):
            node = node[int(p)]
        elif isinstance(node, dict):
            node = node.setdefault(p, {})
        else:
            raise ScenarioError(f"cannot descend into {'.'.join(parts[: i + 1])!r}", file, key)
    last = parts[-1]
    if isinstance(node, list) and last.isdigit() and int(last) < len(node):
        node[int(last)] = value
    elif isinstance(node, dict):
        node[last] = value
    else:
        raise ScenarioError(f"cannot set {key!r}", file, key)


@dataclass
class Built:
    """The objects of one run."""

    scenario: S.Scenario
    file: str
    model: RobotModel
    stack: TaskStack
    controller: Any
    simulator: Any
    schedule: EventSchedule
    q0: np.ndarray
    v0: np.ndarray
    controller_kind: str
    weighting: str
    walk: Walk | None = None


def build(
    scenario: S.Scenario,
    file: str = "<scenario>",
    controller: str | None = None,
    weighting: str | None = None,
    without_event: str | None = None,
) -> Built:
    """Build a run, one builder per section; ``controller``/``weighting`` override the file,
    ``without_event`` drops one event (twin runs). Everything is built fresh; the robot
    description is parsed once (the simulator gets a copy of the model)."""
    kind, override = controller_kind(scenario, controller)
    wname = weighting or scenario.weighting
    model = build_robot(scenario.robot, file)
    q0, v0 = build_initial_state(scenario.initial_state, model, file)
    walk = build_walk(scenario.walking, model, q0, file)
    if walk is not None and scenario.duration is None:
        scenario = scenario.model_copy(update={"duration": walk.schedule.duration + 0.5})
    stack = build_stack(scenario.tasks, model, q0, walk, kind, override, wname, file)
    schedule = build_events(scenario, model, q0, file, without_event)
    contacts = build_contacts(scenario.contacts, model, walk, file)
    ctrl = build_controller(scenario.solver, stack, contacts, model, file, scenario.simulator.dt)
    sim = build_simulator(scenario.simulator, model, file)
    return Built(scenario, file, model, stack, ctrl, sim, schedule, q0, v0, kind, wname, walk)


# kept for callers of the old loader: loader._com(model, q) (tests)
_com = RobotModel.com_at
