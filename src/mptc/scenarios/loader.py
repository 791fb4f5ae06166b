"""Read a scenario file and build the objects of one run from it.

``load(name_or_path)`` validates the YAML against :mod:`mptc.scenarios.schema` and raises
:class:`~mptc.errors.ScenarioError` naming the file, the key path and what was expected.
``build(scenario, ...)`` turns a validated scenario into robot, stack, controller, initial
state, simulator and events; everything is built fresh, so twin runs share no state.
"""

from __future__ import annotations

import fnmatch
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
import yaml
from pydantic import ValidationError

from mptc import references as refs
from mptc.controller import Controller
from mptc.errors import ConfigurationError, MptcError, ScenarioError, UnknownJointError
from mptc.laws import IDLaw, Law, MPTCLaw
from mptc.model import RobotModel
from mptc.robots import load as load_robot
from mptc.scenarios import schema as S
from mptc.sim.events import (
    Event,
    EventSchedule,
    ExternalWrench,
    ReferenceChange,
    TorqueOffset,
    VelocityJump,
)
from mptc.sim.pinocchio_sim import PinocchioSimulator
from mptc.stack import TaskStack, fully_coupled
from mptc.tasks import AngularMomentumTask, CartesianTask, CoMTask, JointTask, Task
from mptc.tasks.dcm import DCMTask
from mptc.walking import DCMPlan, WalkSchedule, plan_footsteps

if TYPE_CHECKING:
    from mptc.contacts import Contact
    from mptc.sim.mujoco_sim import MujocoSimulator
from mptc.walking.references import (
    FootOrientationReference,
    FootPositionReference,
    HeadingReference,
)

CONTROLLERS = ("mptc", "id", "pdplus")


def builtin_names() -> list[str]:
    """Names of the built-in scenarios (files in this package)."""
    folder = resources.files("mptc.scenarios")
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml"))


def scenario_path(name_or_path: str) -> Path:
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
    """Build a run; ``controller``/``weighting`` override the file, ``without_event`` drops one."""
    override = controller or scenario.controller
    kind = override or ("hybrid" if any(t.law == "id" for t in scenario.tasks) else "mptc")
    if override is not None and override not in CONTROLLERS:
        raise ScenarioError(f"unknown controller {kind!r}; use one of {', '.join(CONTROLLERS)}")
    wname = weighting or scenario.weighting
    try:
        model = load_robot(scenario.robot)
    except MptcError as exc:
        raise ScenarioError(str(exc), file, "robot") from None
    q0, v0 = _initial_state(scenario.initial_state, model, file)
    walk = None
    if scenario.walking is not None:
        try:
            walk = Walk.build(scenario.walking, model, q0)
        except MptcError as exc:
            raise ScenarioError(str(exc), file, "walking") from None
        if scenario.duration is None:
            scenario = scenario.model_copy(update={"duration": walk.schedule.duration + 0.5})
    stack = TaskStack(model, weighting=wname)
    for i, spec in enumerate(scenario.tasks):
        key = f"tasks[{i}] ({spec.name})"
        try:
            task = _task(spec, model, q0, key, file, walk)
            stack.add(task, _law(spec, override), spec.weight)
        except ScenarioError:
            raise
        except MptcError as exc:
            raise ScenarioError(str(exc), file, key) from None
    if kind == "pdplus":
        stack = fully_coupled(stack)
    task_names = {t.name for t in scenario.tasks}
    events: list[Event] = []
    for i, ev in enumerate(scenario.events):
        if ev.name == without_event:
            continue
        try:
            events.append(_event(ev, model, scenario, q0, task_names, file, f"events[{i}]"))
        except ScenarioError:
            raise
        except MptcError as exc:
            raise ScenarioError(str(exc), file, f"events[{i}] ({ev.name})") from None
    names = [e.name for e in scenario.events]
    for i, chk in enumerate(scenario.decoupling_checks):
        if chk.event not in names:
            raise ScenarioError(
                f"unknown event {chk.event!r}; events are {names}",
                file,
                f"decoupling_checks[{i}].event",
            )
        if chk.group not in task_names:
            raise ScenarioError(
                f"unknown task {chk.group!r}; tasks are {sorted(task_names)}",
                file,
                f"decoupling_checks[{i}].group",
            )
    sim_spec = scenario.simulator
    p = sim_spec.plant
    plant = load_robot(scenario.robot)
    if p.mass_scale != 1.0 or (p.inertia_scale not in (None, 1.0)):
        plant = plant.scaled(p.mass_scale, p.inertia_scale)
    contacts = contacts_from(scenario.contacts, model, file)
    if walk is not None:
        walk.attach_contacts(contacts)
    solver = scenario.solver.type or ("qp" if contacts or model.floating_base else "pinv")
    try:
        if solver == "qp":
            from mptc.controller import QPController

            ctrl: Controller | QPController = QPController(
                stack,
                contacts,
                backend=scenario.solver.backend,
                torque_limits=None if scenario.solver.torque_limits else np.full(model.n_act, 1e9),
                rigid_contacts=scenario.solver.rigid_contacts,
                warm_start=scenario.solver.warm_start,
            )
        else:
            if contacts:
                raise ScenarioError(
                    "contacts need the QP solver: set solver.type: qp", file, "solver.type"
                )
            ctrl = Controller(stack)
    except ScenarioError:
        raise
    except MptcError as exc:
        raise ScenarioError(str(exc), file, "solver") from None
    sim: PinocchioSimulator | MujocoSimulator
    try:
        if sim_spec.type == "mujoco":
            from mptc.sim.mujoco_sim import MujocoSimulator

            g = sim_spec.ground
            ground: dict[str, Any] = {
                k: v
                for k, v in (("ground_stiffness", g.stiffness), ("ground_damping", g.damping))
                if v is not None
            }
            sim = MujocoSimulator(
                load_robot(scenario.robot),
                sim_spec.dt,
                sim_spec.substeps,
                friction=g.friction,
                ground_solref=(g.timeconst, g.dampratio),
                mass_scale=p.mass_scale,
                inertia_scale=p.inertia_scale,
                joint_damping=p.viscous_friction,
                joint_frictionloss=p.coulomb_friction,
                **ground,
            )
        else:
            sim = PinocchioSimulator(
                plant, sim_spec.dt, sim_spec.integrator, p.viscous_friction, p.coulomb_friction
            )
    except MptcError as exc:
        raise ScenarioError(str(exc), file, "simulator") from None
    schedule = EventSchedule(events)
    return Built(scenario, file, model, stack, ctrl, sim, schedule, q0, v0, kind, wname, walk)


# ----------------------------------------------------------------------------- helpers
def _initial_state(
    spec: S.InitialState, model: RobotModel, file: str
) -> tuple[np.ndarray, np.ndarray]:
    if spec.q == "reference":
        q = model.q_reference.copy()
    else:
        q = _sized(spec.q, model.nq, file, "initial_state.q")
    if isinstance(spec.q_offset, dict):
        for joint, dq in spec.q_offset.items():
            try:
                q[model.joint_q_index(joint)] += dq
            except MptcError as exc:
                raise ScenarioError(str(exc), file, f"initial_state.q_offset.{joint}") from None
    elif spec.q_offset is not None:
        qi, _ = model.joint_indices(model.joint_names)
        q[qi] += _sized(spec.q_offset, model.n_act, file, "initial_state.q_offset")
    v = np.zeros(model.nv) if spec.v is None else _sized(spec.v, model.nv, file, "initial_state.v")
    return q, v


def _sized(value: object, n: int, file: str, key: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (n,):
        raise ScenarioError(
            f"expected a list of {n} numbers, got {len(np.atleast_1d(arr))}", file, key
        )
    return arr


def _resolve(
    value: object, at_ref: np.ndarray, at_init: np.ndarray, n: int, file: str, key: str
) -> np.ndarray:
    if value == "reference":
        return at_ref.copy()
    if value == "initial":
        return at_init.copy()
    return _sized(value, n, file, key)


def vector_reference(
    spec: object, at_ref: np.ndarray, at_init: np.ndarray, file: str, key: str
) -> refs.VectorReference:
    """A VectorReference from its spec; "reference"/"initial" resolve to the given values."""
    n = at_ref.size
    if isinstance(spec, S.ConstantRef):
        val = _resolve(spec.value, at_ref, at_init, n, file, f"{key}.value")
        if spec.offset is not None:
            val = val + _sized(spec.offset, n, file, f"{key}.offset")
        return refs.Constant(val)
    if isinstance(spec, S.MinJerkRef):
        start = _resolve(spec.start, at_ref, at_init, n, file, f"{key}.start")
        goal = _sized(spec.goal, n, file, f"{key}.goal")
        return refs.MinimumJerk(
            start, start + goal if spec.goal_is_offset else goal, spec.t_start, spec.duration
        )
    assert isinstance(spec, S.SineRef)
    off = _resolve(spec.offset, at_ref, at_init, n, file, f"{key}.offset")
    try:
        return refs.Sinusoid(off, spec.amplitude, spec.frequency, spec.phase, spec.ramp)
    except MptcError as exc:
        raise ScenarioError(str(exc), file, key) from None


def expand_joints(joints: list[str] | str, model: RobotModel) -> list[str]:
    """Joint names from a list that may hold shell-style patterns ("leg_*"), or "all"."""
    if joints == "all":
        return list(model.joint_names)
    out: list[str] = []
    for pat in joints:
        if any(ch in pat for ch in "*?["):
            hit = [j for j in model.joint_names if fnmatch.fnmatchcase(j, pat)]
            if not hit:
                raise UnknownJointError(pat, model.joint_names)
            out += [j for j in hit if j not in out]
        else:
            model.joint_v_index(pat)
            out.append(pat)
    return out


def _task(
    spec: S.TaskSpec,
    model: RobotModel,
    q0: np.ndarray,
    key: str,
    file: str,
    walk: Walk | None = None,
) -> Task:
    if isinstance(spec, (S.DCMTaskSpec, S.FootTaskSpec)) or (
        isinstance(spec, S.CartesianTaskSpec) and spec.orientation.follow_heading
    ):
        if walk is None:
            raise ScenarioError(
                f"a task of type {spec.type!r} or with follow_heading needs a 'walking' section",
                file,
                key,
            )
        if isinstance(spec, S.DCMTaskSpec):
            return DCMTask(model, walk.plan, spec.k_xi, name=spec.name)
        if isinstance(spec, S.FootTaskSpec):
            return CartesianTask(
                model,
                walk.frames[spec.side],
                position=walk.foot_position[spec.side],
                orientation=walk.foot_orientation[spec.side],
                name=spec.name,
            )
    if isinstance(spec, S.JointTaskSpec):
        joints = expand_joints(spec.joints, model)
        task = JointTask(model, list(joints), name=spec.name)
        task.set_reference(
            vector_reference(
                spec.reference,
                model.q_reference[task.q_idx],
                q0[task.q_idx],
                file,
                f"{key}.reference",
            )
        )
        return task
    if isinstance(spec, S.CoMTaskSpec):
        c_ref, c_init = _com(model, model.q_reference), _com(model, q0)
        ref = vector_reference(spec.reference, c_ref, c_init, file, f"{key}.reference")
        return CoMTask(model, ref, spec.axes, name=spec.name)
    if isinstance(spec, S.AngularMomentumTaskSpec):
        return AngularMomentumTask(model, name=spec.name)
    fid = model.frame_id(spec.frame)
    at_ref, at_init = _placement(model, fid, model.q_reference), _placement(model, fid, q0)
    pos = vector_reference(
        spec.position, at_ref.translation, at_init.translation, file, f"{key}.position"
    )
    o = spec.orientation
    if o.rpy == "reference":
        R0 = at_ref.rotation.copy()
    elif o.rpy == "initial":
        R0 = at_init.rotation.copy()
    else:
        R0 = refs.rpy_to_matrix(_sized(o.rpy, 3, file, f"{key}.orientation.rpy"))
    if o.rpy_offset is not None:
        R0 = refs.rpy_to_matrix(_sized(o.rpy_offset, 3, file, f"{key}.orientation.rpy_offset")) @ R0
    angle = None
    if o.angle is not None:
        if o.axis is None:
            raise ScenarioError(
                "an orientation 'angle' trajectory needs an 'axis'", file, f"{key}.orientation.axis"
            )
        angle = vector_reference(
            o.angle, np.zeros(1), np.zeros(1), file, f"{key}.orientation.angle"
        )
    if o.follow_heading:
        assert walk is not None
        orient: refs.OrientationReference = HeadingReference(
            R0, [walk.foot_orientation["left"], walk.foot_orientation["right"]]
        )
    else:
        orient = refs.OrientationReference(R0, o.axis, angle)
    return CartesianTask(model, spec.frame, spec.axes, pos, orient, name=spec.name)


def _law(spec: S.TaskSpec, override: str | None) -> Law:
    """The task's law: the run's override ("id"; "mptc"/"pdplus" give MPTC), else the file's."""
    if override == "id" or (override is None and spec.law == "id"):
        g = spec.id_gains
        return IDLaw(spec.K, spec.D, None if g is None else g.kp, None if g is None else g.kd)
    return MPTCLaw(spec.K, spec.D)


class Walk:
    """The walking plan of a scenario: footsteps, schedule, DCM plan and foot references."""

    def __init__(
        self, spec: S.WalkingSpec, schedule: WalkSchedule, plan: DCMPlan, frames: dict[str, str]
    ) -> None:
        self.spec, self.schedule, self.plan, self.frames = spec, schedule, plan, frames
        a = spec.apex_height
        self.foot_position = {s: FootPositionReference(schedule, s, a) for s in ("left", "right")}
        self.foot_orientation = {
            s: FootOrientationReference(schedule, s, a) for s in ("left", "right")
        }

    @classmethod
    def build(cls, spec: S.WalkingSpec, model: RobotModel, q0: np.ndarray) -> Walk:
        frames = {"left": spec.left_foot, "right": spec.right_foot}
        poses = {s: _placement(model, model.frame_id(f), q0) for s, f in frames.items()}

        def start(side: str) -> tuple[float, float, float]:
            p, R = poses[side].translation, poses[side].rotation
            return float(p[0]), float(p[1]), float(np.arctan2(R[1, 0], R[0, 0]))

        width = spec.step_width or float(
            np.linalg.norm(poses["left"].translation[:2] - poses["right"].translation[:2])
        )
        steps = plan_footsteps(
            spec.steps,
            spec.step_length,
            width,
            spec.turn,
            spec.lateral,
            start("left"),
            start("right"),
            spec.first_side,
        )
        schedule = WalkSchedule(steps, spec.t_ss, spec.t_ds, spec.t_init, spec.t_final)
        com0 = _com(model, q0)
        sole_z = 0.5 * (poses["left"].translation[2] + poses["right"].translation[2])
        z0 = spec.z0 or float(com0[2] - sole_z)
        return cls(spec, schedule, DCMPlan(schedule, z0, com_init=com0), frames)

    def attach_contacts(self, contacts: list) -> None:
        """Let the contacts on the feet follow the schedule (ramped release / activation):
        the schedule's activation is piecewise linear, so it is tabulated once and read with
        an interpolation each tick."""
        from mptc.contacts import PiecewiseLinear

        ramp = self.spec.contact_ramp
        windows = self.schedule.ramp_windows(ramp)
        for c in contacts:
            for side, frame in self.frames.items():
                if c.frame != frame:
                    continue
                # knots straight from the ramp windows, with exact values: 1 on the ground,
                # 0 in the air (evaluating the ramp formula at a window's start gives
                # 1 - 1e-16, and an activation below 1 caps f_z at s f_ramp instead of f_max)
                knots, vals = [0.0], [1.0]  # both feet on the ground at the start
                for w in sorted((w for w in windows if w.side == side), key=lambda w: w.t_start):
                    for x, val in ((w.t_start, 1.0 - w.target), (w.t_end, w.target)):
                        if x > knots[-1]:
                            knots.append(x)
                            vals.append(val)
                        elif val != vals[-1]:
                            raise ConfigurationError(
                                f"contact ramps of the {side} foot overlap at t = {x} s; "
                                "use a shorter walking.contact_ramp"
                            )
                if self.schedule.duration > knots[-1]:
                    knots.append(self.schedule.duration)
                    vals.append(vals[-1])
                c.schedule = PiecewiseLinear(knots, vals)


def _com(model: RobotModel, q: np.ndarray) -> np.ndarray:
    return np.array(pin.centerOfMass(model.model, model.model.createData(), q))


def contacts_from(specs: list[S.ContactSpec], model: RobotModel, file: str) -> list[Contact]:
    """Contact objects of the QP from their specs (typed errors name the contact key)."""
    from mptc.contacts import PointContact, SurfaceContact

    out: list[Contact] = []
    for i, c in enumerate(specs):
        key = f"contacts[{i}]"
        try:
            if c.type == "surface":
                if c.length is None or c.width is None:
                    raise ScenarioError(
                        "a surface contact needs 'length' and 'width' [m]", file, key
                    )
                out.append(
                    SurfaceContact(
                        model, c.frame, c.length, c.width, c.mu, c.f_min, c.f_max, c.name
                    )
                )
            else:
                out.append(PointContact(model, c.frame, c.mu, c.f_min, c.f_max, c.name))
        except ScenarioError:
            raise
        except MptcError as exc:
            raise ScenarioError(str(exc), file, key) from None
    return out


def _placement(model: RobotModel, fid: int, q: np.ndarray) -> pin.SE3:
    data = model.model.createData()
    pin.framesForwardKinematics(model.model, data, q)
    return data.oMf[fid].copy()


def _event(
    ev: S.EventSpec,
    model: RobotModel,
    scenario: S.Scenario,
    q0: np.ndarray,
    task_names: set[str],
    file: str,
    key: str,
) -> Event:
    if isinstance(ev, S.VelocityJumpSpec):
        if ev.task is not None:
            if ev.task not in task_names:
                raise ScenarioError(
                    f"unknown task {ev.task!r}; tasks are {sorted(task_names)}", file, f"{key}.task"
                )
            spec = next(t for t in scenario.tasks if t.name == ev.task)
            if not isinstance(spec, S.JointTaskSpec):
                raise ScenarioError(
                    "a velocity jump by task needs a joint task; give 'joints'", file, f"{key}.task"
                )
            joints = expand_joints(spec.joints, model)
        else:
            joints = ev.joints or []
        _, vi = model.joint_indices(list(joints))
        return VelocityJump(ev.name, ev.at, vi, _sized(ev.delta, len(vi), file, f"{key}.delta"))
    if isinstance(ev, S.ReferenceChangeSpec):
        if ev.task not in task_names:
            raise ScenarioError(
                f"unknown task {ev.task!r}; tasks are {sorted(task_names)}", file, f"{key}.task"
            )
        spec = next(t for t in scenario.tasks if t.name == ev.task)
        if isinstance(spec, S.JointTaskSpec):
            joints = expand_joints(spec.joints, model)
            qi, _ = model.joint_indices(list(joints))
            ref = vector_reference(
                ev.reference, model.q_reference[qi], q0[qi], file, f"{key}.reference"
            )
        elif isinstance(spec, S.CoMTaskSpec):
            ref = vector_reference(
                ev.reference,
                _com(model, model.q_reference),
                _com(model, q0),
                file,
                f"{key}.reference",
            )
        elif isinstance(spec, S.CartesianTaskSpec):
            fid = model.frame_id(spec.frame)
            ref = vector_reference(
                ev.reference,
                _placement(model, fid, model.q_reference).translation,
                _placement(model, fid, q0).translation,
                file,
                f"{key}.reference",
            )
        else:
            raise ScenarioError(
                f"task {ev.task!r} is a {spec.type} task; reference changes apply to joint, "
                "cartesian (position) and com tasks",
                file,
                f"{key}.task",
            )
        return ReferenceChange(ev.name, ev.at, ev.task, ref)
    if isinstance(ev, S.TorqueOffsetSpec):
        if ev.end <= ev.start:
            raise ScenarioError("end must be after start", file, f"{key}.end")
        tau = _sized(ev.tau, model.n_act, file, f"{key}.tau")  # actuated joints only
        return TorqueOffset(ev.name, ev.start, ev.end, tau)
    assert isinstance(ev, S.ExternalWrenchSpec)
    if ev.end <= ev.start:
        raise ScenarioError("end must be after start", file, f"{key}.end")
    model.frame_id(ev.frame)
    return ExternalWrench(
        ev.name, ev.start, ev.end, ev.frame, _sized(ev.wrench, 6, file, f"{key}.wrench")
    )
