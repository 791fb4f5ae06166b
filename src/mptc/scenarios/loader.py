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
* :mod:`~mptc.scenarios.build_simulator` -- ``simulator`` (a copy of the robot model; the
  contacts' collision geometry resolved first, :func:`~mptc.scenarios.build_simulator.contact_geometry`)

The result is a :class:`~mptc.scenarios.spec.RunSpec` (``Built``): typed, resolved objects
and settings; the run reads nothing else. Everything is built fresh, so twin runs share no
state.
"""

from __future__ import annotations

from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from mptc.errors import ScenarioError
from mptc.extras import needs
from mptc.gains import loop_integrator
from mptc.model import RobotModel

# the YAML reader shared by every file the project reads (re-exported: loader.parse_yaml)
from mptc.safe_yaml import parse_yaml, read_text
from mptc.safe_yaml import short as _short
from mptc.scenarios import schema as S
from mptc.scenarios.build_contacts import add_contact_frames, build_contacts, contacts_from
from mptc.scenarios.build_events import build_events, decoupling_checks
from mptc.scenarios.build_robot import build_initial_state, build_robot
from mptc.scenarios.build_simulator import build_simulator, contact_geometry
from mptc.scenarios.build_solver import build_controller
from mptc.scenarios.build_tasks import (
    CONTROLLERS,
    build_stack,
    controller_kind,
    expand_joints,
    unset_target,
    vector_reference,
)
from mptc.scenarios.build_walking import build_walk
from mptc.scenarios.common import at_key
from mptc.scenarios.spec import PushTestSettings, RunSettings, RunSpec, SensorNoiseSettings
from mptc.walking.walk import Walk

with needs("cli"):
    from pydantic import ValidationError

__all__ = [
    "CONTROLLERS",
    "Built",
    "RunSpec",
    "RunSettings",
    "Walk",
    "build",
    "builtin_names",
    "contacts_from",
    "expand_joints",
    "load",
    "parse_yaml",
    "read_text",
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


_TYPE_LABELS = {"float", "int", "str", "bool", "list", "dict", "tuple", "none", "is-instance"}


def _key_path(loc: tuple, raw: object) -> str:
    """A pydantic error location as the key path of the file, ``tasks[2].K``: the tags
    pydantic adds for a discriminated union (``tasks.2.joint.K``) are dropped by following
    the location through the raw data."""
    out = ""
    node = raw
    for p in loc:
        if isinstance(p, str) and not (isinstance(node, dict) and p in node):
            if p[:1].isupper() and isinstance(getattr(S, p, None), type):
                continue  # the label of a union member that is a section (RobotFileSpec)
            if "[" in p or p in _TYPE_LABELS or not isinstance(node, dict):
                continue  # the label of a union member (``list[float]``), not a key
            if node.get("type", "constant") == p or p in ("constant", "min_jerk", "sine"):
                continue  # a union tag, not a key of the file
        if isinstance(p, int):
            out += f"[{p}]"
            node = node[p] if isinstance(node, list) and 0 <= p < len(node) else None
        else:
            out += f".{p}" if out else str(p)
            node = node.get(p) if isinstance(node, dict) else None
    return out


def _missing_tag(err: Any) -> str:
    """The message of a mapping without the key that says its kind (``type``): a misspelt
    key is named as such."""
    import difflib

    tag = str((err.get("ctx") or {}).get("discriminator", "type")).strip("'")
    given = err.get("input")
    keys = [str(k) for k in given] if isinstance(given, dict) else []
    close = difflib.get_close_matches(tag, keys, n=1, cutoff=0.6)
    if close:
        return f"unknown key {close[0]!r}; did you mean {tag!r}? (it says which kind this is)"
    return f"missing key {tag!r} (it says which kind this is; see docs/scenarios.md)"


def _validation_error(exc: ValidationError, file: str, raw: object) -> ScenarioError:
    # an unknown key explains the other errors it causes (a misspelt required key): first
    errs = sorted(exc.errors(), key=lambda e: e["type"] != "extra_forbidden")
    err = errs[0]
    loc = tuple(err["loc"])
    cause = (err.get("ctx") or {}).get("error")
    if isinstance(cause, S.SpecError):
        # a cross-key check: loc is the model that raised it, cause.key the key below it
        prefix = _key_path(loc, raw)
        key = f"{prefix}.{cause.key}" if prefix else cause.key
        return ScenarioError(cause.message, file, key)
    key = _key_path(loc, raw)
    if err["type"] == "extra_forbidden":
        msg = f"unknown key {_short(loc[-1])}; see docs/scenarios.md for the valid keys"
    elif err["type"] == "missing":
        msg = f"missing key {_short(loc[-1])} (required; see docs/scenarios.md)"
    elif err["type"] == "union_tag_not_found":
        msg = _missing_tag(err)
    elif err["type"] == "union_tag_invalid":
        ctx = err.get("ctx") or {}
        tag = str(ctx.get("discriminator", "type")).strip("'")
        key = f"{key}.{tag}" if key else tag
        msg = f"unknown {tag} {_short(ctx.get('tag'))}; expected one of {ctx.get('expected_tags')}"
    elif err["type"] == "finite_number":
        msg = f"must be a finite number, got {_short(err.get('input'))}"
    else:
        text = str(err["msg"]).removeprefix("Value error, ")
        msg = f"{text} (got {_short(err.get('input'))})"
    if not key:
        key = "(top level)"
    return ScenarioError(msg, file, key)


#: the "file" named in errors about a scenario given as a mapping (its relative paths are
#: relative to the working directory)
DICT_SOURCE = "<dict>"


def load(
    name_or_path: str | Path | Mapping[str, Any], overrides: list[str] | None = None
) -> tuple[S.Scenario, str]:
    """Validate a scenario: a built-in name, a file path, or a mapping with the keys of a
    scenario file (errors then name the file :data:`DICT_SOURCE`); returns (scenario, file
    path as text).

    ``overrides``: ``"dotted.key=value"`` strings applied before validation, the value read as
    YAML (e.g. ``"simulator.plant.mass_scale=1.1"``, ``"tasks.0.K=[100, 100, 100]"``).
    Every problem is a ScenarioError naming the file and the key (or the line of a file that
    is not UTF-8 or not YAML); messages echo at most :data:`MAX_ECHO` characters of input.
    """
    raw: object
    if not isinstance(name_or_path, (str, Path, Mapping)):
        raise ScenarioError(
            "a scenario is a built-in name, a file path or a mapping of a scenario file's keys, "
            f"got {type(name_or_path).__name__}",
            DICT_SOURCE,
        )
    if isinstance(name_or_path, Mapping):
        file = DICT_SOURCE
        raw = plain(name_or_path, file)  # a copy, numpy values made Python ones
    else:
        path = scenario_path(str(name_or_path))
        file = str(path)
        raw = parse_yaml(read_text(path), file)
    if not isinstance(raw, dict):
        raise ScenarioError("a scenario file must be a mapping of keys to values", file)
    for item in override_strings(overrides, file):
        _override(raw, item, file)
    try:
        return S.Scenario.model_validate(raw), file
    except ValidationError as exc:
        raise _validation_error(exc, file, raw) from None
    except RecursionError:
        raise ScenarioError("the file is nested too deeply", file) from None


#: the types a scenario value may have once numpy's are made plain (what YAML gives)
_PLAIN = (bool, int, float, str, type(None))


def plain(value: object, file: str = DICT_SOURCE, key: str | None = None) -> object:
    """``value`` with numpy scalars and arrays made Python numbers and lists (a scenario
    mapping or an override from Python, e.g. ``np.float64(0.05)``, ``np.zeros(7)``); a value
    a scenario file could not hold (an object, a complex number, a non-text key) is a
    ScenarioError at ``key``."""
    try:
        return _plain(value, key or "")
    except RecursionError:
        raise ScenarioError("the value is nested too deeply", file, key) from None
    except TypeError as exc:
        message, where = exc.args  # raised by _plain: (message, key path)
        raise ScenarioError(message, file, where or key) from None


def _plain(value: object, key: str) -> object:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    elif isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, _PLAIN):
        return value
    if isinstance(value, Mapping):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise TypeError(f"keys are text, got {type(k).__name__} {k!r}", key)
            out[k] = _plain(v, f"{key}.{k}" if key else k)
        return out
    if isinstance(value, (list, tuple)):
        return [_plain(v, f"{key}[{i}]") for i, v in enumerate(value)]
    raise TypeError(
        f"a scenario value is a number, text, true/false, null, a list or a mapping (numpy "
        f"scalars and arrays too), got {type(value).__name__}",
        key,
    )


def override_strings(overrides: object, file: str = DICT_SOURCE) -> list[str]:
    """Overrides from Python as ``--set`` strings: a mapping ``{"dotted.key": value}`` (values
    made :func:`plain`, then written as YAML) or a list of ``"dotted.key=value"`` strings;
    anything else (``[1]``, ``[None]``, a bare string) is a ScenarioError saying what to give."""
    if overrides is None:
        return []
    if isinstance(overrides, Mapping):
        edits = []
        for k, v in overrides.items():
            if not isinstance(k, str) or not k.strip():
                raise ScenarioError(
                    f"an override key is a dotted key as text (e.g. 'duration'), got {k!r}", file
                )
            with needs("cli"):
                import yaml

            text = yaml.safe_dump(plain(v, file, k), default_flow_style=True)
            edits.append(f"{k}={text.strip().removesuffix('...').strip()}")
        return edits
    if isinstance(overrides, (list, tuple)):
        for i, item in enumerate(overrides):
            if not isinstance(item, str):
                raise ScenarioError(
                    f"overrides[{i}] is {type(item).__name__} {_short(item)}; give "
                    "'dotted.key=value' strings, or a mapping {'dotted.key': value}",
                    file,
                )
        return list(overrides)
    raise ScenarioError(
        f"overrides are a mapping {{'dotted.key': value}} or a list of 'dotted.key=value' "
        f"strings, got {type(overrides).__name__}",
        file,
    )


def _override(raw: dict, item: str, file: str) -> None:
    key, sep, text = item.partition("=")
    if not sep or not key.strip():
        raise ScenarioError(f"an override must look like key.path=value, got {item!r}", file)
    value = parse_yaml(text, file, key)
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


#: the objects of one run (the name callers know; :class:`~mptc.scenarios.spec.RunSpec`)
Built = RunSpec


def fall_height(scenario: S.Scenario, q0: np.ndarray, floating_base: bool) -> float:
    """The base height [m] below which a floating-base run has fallen: ``fall_height``
    (absolute), else the initial base height less ``fall_drop``, else
    (1 - :data:`FALL_DROP_FRACTION`) x the initial base height (fixed base: 0, unused)."""
    if scenario.fall_height is not None:
        return scenario.fall_height
    if not floating_base:
        return 0.0
    h0 = float(q0[2])
    drop = scenario.fall_drop if scenario.fall_drop is not None else FALL_DROP_FRACTION * h0
    return h0 - drop


#: default fall: the base lower than 60 % of its initial height (Talos: 0.61 m of 1.02 m)
FALL_DROP_FRACTION = 0.4


def build(
    scenario: S.Scenario,
    file: str = "<scenario>",
    controller: str | None = None,
    weighting: str | None = None,
    without_event: str | None = None,
) -> Built:
    """Build a run (:class:`~mptc.scenarios.spec.RunSpec`), one builder per section;
    ``controller``/``weighting`` override the file, ``without_event`` drops one event (twin
    runs). Everything is built fresh; the robot description is parsed once (the simulator
    gets a copy of the model)."""
    kind, override = controller_kind(scenario, controller)
    wname = weighting or scenario.weighting
    model = build_robot(scenario.robot, file, mujoco=scenario.simulator.type == "mujoco")
    add_contact_frames(scenario.contacts, model, file)
    q0, v0 = build_initial_state(scenario.initial_state, model, file, scenario.contacts)
    walk = build_walk(scenario.walking, model, q0, file)
    if walk is not None and scenario.duration is None:
        scenario = scenario.model_copy(update={"duration": walk.schedule.duration + 0.5})
        try:
            S.check_timing(scenario)
        except S.SpecError as exc:
            raise ScenarioError(
                f"{exc.message} (duration defaults to the walk + 0.5 s)", file, exc.key
            ) from None
    unset = unset_target(model, scenario.initial_state)
    stack = build_stack(
        scenario.tasks, model, q0, walk, kind, override, wname, file, scenario.granularity, unset
    )
    if scenario.push_test is not None:
        with at_key(file, "push_test.frame"):
            model.frame_id(scenario.push_test.frame)
    schedule = build_events(scenario, model, q0, file, without_event)
    contacts = build_contacts(scenario.contacts, model, walk, file)
    checks = decoupling_checks(scenario, model, file)
    ctrl = build_controller(scenario.solver, stack, contacts, model, file, scenario.simulator.dt)
    geometry = contact_geometry(scenario.contacts)
    sim = build_simulator(scenario.simulator, model, file, geometry)
    settings = run_settings(scenario, fall_height(scenario, q0, model.floating_base))
    return RunSpec(
        file=file,
        model=model,
        stack=stack,
        controller=ctrl,
        simulator=sim,
        schedule=schedule,
        q0=q0,
        v0=v0,
        controller_kind=kind,
        weighting=wname,
        settings=settings,
        scenario=scenario,
        checks=checks,
        walk=walk,
        contacts=tuple(contacts),
        contact_held_tasks=contact_held_tasks(scenario),
        push_test=push_test_settings(scenario.push_test),
    )


def contact_held_tasks(scenario: S.Scenario) -> tuple[str, ...]:
    """Tasks whose frame is a contact (a walking foot task, or a Cartesian task on a contact
    frame): a contact, not eq. (17)'s error dynamics, holds them while it is active
    (:func:`mptc.gains.scenario_stability` makes no per-task estimate of them)."""
    if not scenario.contacts and scenario.walking is None:
        return ()
    frames = {c.frame for c in scenario.contacts}
    return tuple(
        t.name for t in scenario.tasks if t.type == "foot" or getattr(t, "frame", None) in frames
    )


def push_test_settings(spec: S.PushTest | None) -> PushTestSettings | None:
    """Key ``push_test`` with its directions normalised (the frame is checked by build)."""
    if spec is None:
        return None
    unit = [np.asarray(d, float) / np.linalg.norm(d) for d in spec.directions]
    return PushTestSettings(
        frame=spec.frame,
        at=float(spec.at),
        duration=float(spec.duration),
        impulses=tuple(float(x) for x in spec.impulses),
        directions=tuple((float(d[0]), float(d[1]), float(d[2])) for d in unit),
    )


def run_settings(scenario: S.Scenario, fall: float) -> RunSettings:
    """The :class:`RunSettings` of a scenario whose ``duration`` is known (a walk's set by
    :func:`build`); ``fall`` [m] from :func:`fall_height`."""
    assert scenario.duration is not None  # required without a walk, set by build with one
    noise = scenario.simulator.sensor_noise
    return RunSettings(
        name=scenario.name,
        robot_label=scenario.robot_label,
        duration=float(scenario.duration),
        dt=float(scenario.simulator.dt),
        log_every=int(scenario.log_every),
        fall_height=float(fall),
        sensor_noise=None if noise is None else SensorNoiseSettings(**noise.model_dump()),
        simulator=scenario.simulator.type,
        loop_integrator=loop_integrator(scenario.simulator.type, scenario.simulator.integrator),
    )


# kept for callers of the old loader: loader._com(model, q) (tests)
_com = RobotModel.com_at
