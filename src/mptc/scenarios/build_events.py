"""Sections ``events`` and ``decoupling_checks``: the events of a run (velocity jumps,
reference changes, joint torque offsets tau_int, external wrenches) in an EventSchedule."""

from __future__ import annotations

import numpy as np

from mptc.errors import ScenarioError
from mptc.model import RobotModel
from mptc.scenarios import schema as S
from mptc.scenarios.build_tasks import expand_joints, reference_anchors, vector_reference
from mptc.scenarios.common import at_key, sized
from mptc.scenarios.spec import DecouplingCheck
from mptc.sim.events import (
    Event,
    EventSchedule,
    ExternalWrench,
    Grab,
    ReferenceChange,
    TorqueOffset,
    VelocityJump,
)


def build_events(
    scenario: S.Scenario,
    model: RobotModel,
    q0: np.ndarray,
    file: str,
    without_event: str | None = None,
) -> EventSchedule:
    """The events of key ``events`` except the one named ``without_event`` (twin runs); a bad
    event is a ScenarioError at ``events[i]`` or one of its keys. Validates
    ``decoupling_checks`` too (they name an event and a task)."""
    events: list[Event] = []
    for i, ev in enumerate(scenario.events):
        if ev.name == without_event:
            continue
        with at_key(file, f"events[{i}] ({ev.name})"):
            events.append(build_event(ev, model, scenario, q0, file, f"events[{i}]"))
    if scenario.random_pushes is not None:
        with at_key(file, "random_pushes.frame"):
            model.frame_id(scenario.random_pushes.frame)
        assert scenario.duration is not None  # set by the loader before the events
        events += random_pushes(scenario.random_pushes, scenario.duration)
    check_decoupling(scenario, file)
    return EventSchedule(events)


def random_pushes(spec: S.RandomPushes, duration: float) -> list[Event]:
    """The pushes of key ``random_pushes``: Poisson arrival times (exponential gaps of mean
    1 / rate) in [start, end), magnitude uniform in ``force``, direction uniform in the
    horizontal plane; numpy's generator seeded by ``seed`` (the same pushes every run)."""
    rng = np.random.default_rng(spec.seed)
    end = duration if spec.end is None else min(spec.end, duration)
    out: list[Event] = []
    t = spec.start + rng.exponential(1.0 / spec.rate)
    while t < end:
        f, a = rng.uniform(*spec.force), rng.uniform(0.0, 2.0 * np.pi)
        wrench = np.array([f * np.cos(a), f * np.sin(a), 0.0, 0.0, 0.0, 0.0])
        name = f"random_push_{len(out)}"
        out.append(ExternalWrench(name, float(t), float(t + spec.duration), spec.frame, wrench))
        t += rng.exponential(1.0 / spec.rate)
    return out


def check_decoupling(scenario: S.Scenario, file: str) -> None:
    """Key ``decoupling_checks``: each names an event and a task of the file."""
    events = [e.name for e in scenario.events]
    tasks = {t.name for t in scenario.tasks}
    for i, chk in enumerate(scenario.decoupling_checks):
        if chk.event not in events:
            raise ScenarioError(
                f"unknown event {chk.event!r}; events are {events}",
                file,
                f"decoupling_checks[{i}].event",
            )
        if chk.group not in tasks:
            raise ScenarioError(
                f"unknown task {chk.group!r}; tasks are {sorted(tasks)}",
                file,
                f"decoupling_checks[{i}].group",
            )


def decoupling_checks(
    scenario: S.Scenario, model: RobotModel, file: str
) -> tuple[DecouplingCheck, ...]:
    """Key ``decoupling_checks``, resolved for the metrics: each check's group as joint names
    (a group without ``joints`` is a ScenarioError at ``decoupling_checks[i].group``) and
    the time its event starts (``at``, or ``start`` of a windowed event)."""
    check_decoupling(scenario, file)
    out = []
    for i, chk in enumerate(scenario.decoupling_checks):
        key = f"decoupling_checks[{i}].group"
        spec = _task_spec(scenario, chk.group, file, key)
        joints = getattr(spec, "joints", None)
        if joints is None:
            raise ScenarioError(
                f"task {chk.group!r} has no joints to compare; name a joint task", file, key
            )
        with at_key(file, key):
            names = tuple(expand_joints(joints, model))
        ev = next(e for e in scenario.events if e.name == chk.event)
        at = float(getattr(ev, "at", getattr(ev, "start", 0.0)))
        window = (float(chk.window[0]), float(chk.window[1]))
        out.append(DecouplingCheck(chk.event, chk.group, window, names, at))
    return tuple(out)


def _task_spec(scenario: S.Scenario, name: str, file: str, key: str) -> S.TaskSpec:
    """The spec of task ``name``, else a ScenarioError at ``key`` listing the tasks."""
    spec = next((t for t in scenario.tasks if t.name == name), None)
    if spec is None:
        names = sorted(t.name for t in scenario.tasks)
        raise ScenarioError(f"unknown task {name!r}; tasks are {names}", file, key)
    return spec


def _window(start: float, end: float, file: str, key: str) -> None:
    if end <= start:
        raise ScenarioError("end must be after start", file, f"{key}.end")


def build_event(
    ev: S.EventSpec, model: RobotModel, scenario: S.Scenario, q0: np.ndarray, file: str, key: str
) -> Event:
    """One event of key ``key`` (``events[i]``). Sizes: a velocity jump's ``delta`` [rad/s]
    one per joint; a torque offset's ``tau`` [Nm] n_act entries (actuated joints, in
    ``model.joint_names`` order); a wrench [N, Nm] 6 entries (world axes, at the frame)."""
    if isinstance(ev, S.VelocityJumpSpec):
        if ev.task is not None:
            spec = _task_spec(scenario, ev.task, file, f"{key}.task")
            if not isinstance(spec, S.JointTaskSpec):
                raise ScenarioError(
                    "a velocity jump by task needs a joint task; give 'joints'", file, f"{key}.task"
                )
            joints = expand_joints(spec.joints, model)
        else:
            joints = ev.joints or []
        _, vi = model.joint_indices(list(joints))
        return VelocityJump(ev.name, ev.at, vi, sized(ev.delta, len(vi), file, f"{key}.delta"))
    if isinstance(ev, S.ReferenceChangeSpec):
        spec = _task_spec(scenario, ev.task, file, f"{key}.task")
        anchors = reference_anchors(spec, model, q0)
        if anchors is None:
            raise ScenarioError(
                f"task {ev.task!r} is a {spec.type} task; reference changes apply to joint, "
                "cartesian (position) and com tasks",
                file,
                f"{key}.task",
            )
        return reference_change(ev, spec, model, anchors, file, f"{key}.reference")
    if isinstance(ev, S.TorqueOffsetSpec):
        _window(ev.start, ev.end, file, key)
        tau = sized(ev.tau, model.n_act, file, f"{key}.tau")
        return TorqueOffset(ev.name, ev.start, ev.end, tau)
    if isinstance(ev, S.GrabSpec):
        return build_grab(ev, model, scenario, file, key)
    assert isinstance(ev, S.ExternalWrenchSpec)
    _window(ev.start, ev.end, file, key)
    model.frame_id(ev.frame)
    return ExternalWrench(
        ev.name, ev.start, ev.end, ev.frame, sized(ev.wrench, 6, file, f"{key}.wrench")
    )


def reference_change(
    ev: S.ReferenceChangeSpec,
    task: S.TaskSpec,
    model: RobotModel,
    anchors: tuple[np.ndarray, np.ndarray],
    file: str,
    key: str,
) -> ReferenceChange:
    """A reference change (key ``key``: ``events[i].reference``). A target the file leaves
    unset (a constant's ``value``, a sine's ``offset``, a min_jerk's ``start``) is where the
    task is when the event fires (the robot's state then), as a task's unset target is where
    the robot starts: the reference is built again from q at that time. "reference" and
    "initial" keep their meaning (the reference posture, the initial state). The reference
    is built once on load too, so that a bad value fails before the run."""
    at_ref, at_init = anchors
    ref = vector_reference(ev.reference, at_ref, at_init, file, key)
    if not unset_anchor(ev.reference):
        return ReferenceChange(ev.name, ev.at, ev.task, ref)

    def at_state(q: np.ndarray) -> object:
        now = reference_anchors(task, model, q)
        assert now is not None  # a task with a vector reference (checked on load)
        return vector_reference(ev.reference, at_ref, now[1], file, key, unset="initial")

    return ReferenceChange(ev.name, ev.at, ev.task, ref, at_state)


def unset_anchor(spec: S.VectorRef) -> bool:
    """Whether a vector reference's file leaves its anchor unset: a constant's ``value``, a
    sine's ``offset`` (None), a min_jerk's ``start`` (not written)."""
    if isinstance(spec, S.MinJerkRef):
        return "start" not in spec.model_fields_set
    return (spec.value if isinstance(spec, S.ConstantRef) else spec.offset) is None


def build_grab(
    ev: S.GrabSpec, model: RobotModel, scenario: S.Scenario, file: str, key: str
) -> Grab:
    """A grab event (a person's spring-damper hold on ``frame``, MuJoCo only): ``stiffness``
    [N/m] and ``damping`` [N s/m] a number or 3, ``pull`` [m] 3 entries (world axes)."""
    _window(ev.start, ev.end, file, key)
    if scenario.simulator.type != "mujoco":
        raise ScenarioError(
            "a grab needs the MuJoCo simulator: set simulator.type: mujoco", file, f"{key}.type"
        )
    with at_key(file, f"{key}.frame"):
        model.frame_id(ev.frame)
    for name in ("stiffness", "damping"):
        value = getattr(ev, name)
        if isinstance(value, list):
            sized(value, 3, file, f"{key}.{name}")
    pull = sized(ev.pull, 3, file, f"{key}.pull")
    with at_key(file, key):
        return Grab(
            ev.name, ev.start, ev.end, ev.frame, np.asarray(ev.stiffness, float),
            np.asarray(ev.damping, float), pull, ev.pull_time,
        )  # fmt: skip
