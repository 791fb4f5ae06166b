"""Section ``tasks``: tasks with their references, laws and weights psi_k in a TaskStack.

Also the pieces other sections reuse: joint lists with shell-style patterns
(:func:`expand_joints`), vector references (:func:`vector_reference`) and the values a
task's reference resolves "reference" / "initial" to (:func:`reference_anchors`).
"""

from __future__ import annotations

import fnmatch
import warnings

import numpy as np

from mptc import references as refs
from mptc.errors import GainError, ScenarioError, UnknownJointError
from mptc.gains import damping_from_ratio, task_inverse_inertia
from mptc.granularity import fully_coupled, fully_decoupled
from mptc.laws import IDLaw, Law, MPTCLaw, gain_matrix
from mptc.model import RobotModel
from mptc.scenarios import schema as S
from mptc.scenarios.common import at_key, resolve, sized
from mptc.stack import TaskStack
from mptc.tasks import AngularMomentumTask, CartesianTask, CoMTask, JointTask, Task
from mptc.tasks.dcm import DCMTask
from mptc.walking.references import HeadingReference
from mptc.walking.walk import Walk

CONTROLLERS = ("mptc", "id", "pdplus")


def controller_kind(scenario: S.Scenario, controller: str | None) -> tuple[str, str | None]:
    """(kind, override): the run's controller (``controller`` overrides key ``controller``)
    and the kind it builds, "hybrid" when no override is given and some task has law id."""
    override = controller or scenario.controller
    kind = override or ("hybrid" if any(t.law == "id" for t in scenario.tasks) else "mptc")
    if override is not None and override not in CONTROLLERS:
        raise ScenarioError(f"unknown controller {kind!r}; use one of {', '.join(CONTROLLERS)}")
    return kind, override


def build_stack(
    specs: list[S.TaskSpec],
    model: RobotModel,
    q0: np.ndarray,
    walk: Walk | None,
    kind: str,
    override: str | None,
    weighting: str,
    file: str,
    granularity: str = "tasks",
    unset: str = "reference",
) -> TaskStack:
    """The TaskStack of key ``tasks`` (``specs``) under ``weighting`` (pwow | identity |
    acceleration), laws from :func:`law`, at ``granularity`` (Sec. IV-C): "tasks" as written,
    "fully_coupled" all tasks merged into one (FC-PTC; also for ``kind`` "pdplus"),
    "fully_decoupled" every row its own task (FD-PTC). A bad task is a ScenarioError at
    ``tasks[i] (name)`` or one of its keys. ``unset``: what a Cartesian or CoM target the
    file does not give is (:func:`unset_target`)."""
    stack = TaskStack(model, weighting=weighting)
    for i, spec in enumerate(specs):
        key = f"tasks[{i}] ({spec.name})"
        with at_key(file, key):
            task = build_task(spec, model, q0, key, file, walk, unset)
        with at_key(file, f"{key}.damping_ratio" if spec.D is None else key):
            D = (
                spec.D
                if spec.D is not None
                else ratio_damping(spec, task, model, q0, granularity == "fully_decoupled")
            )
        with at_key(file, key):
            stack.add(task, law(spec, override, D), spec.weight)
    if kind == "pdplus" or granularity == "fully_coupled":
        return fully_coupled(stack)
    if granularity == "fully_decoupled":
        with at_key(file, "granularity"):
            return fully_decoupled(stack)
    return stack


def ratio_damping(
    spec: S.TaskSpec, task: Task, model: RobotModel, q0: np.ndarray, per_row: bool = False
) -> np.ndarray:
    """D of key ``damping_ratio``: :func:`mptc.gains.damping_from_ratio` with the task
    inertia at the initial state (q0, v = 0). ``per_row`` (FD-PTC: every row its own task):
    each row's damping from its own scalar inertia 1 / (J_i M^-1 J_i^T), a diagonal D (K
    must then be diagonal)."""
    assert spec.damping_ratio is not None
    model.update(q0, np.zeros(model.nv))
    Li = task_inverse_inertia(task, model)
    K = gain_matrix(spec.K, task.dim, spec.name, "K (stiffness)")
    if not per_row:
        return damping_from_ratio(K, Li, spec.damping_ratio, spec.name)
    if np.count_nonzero(K - np.diag(np.diag(K))):
        raise GainError(  # at_key names the file and tasks[i].damping_ratio
            f"task {spec.name!r}: FD-PTC (granularity fully_decoupled) needs a diagonal K "
            "to design each row's damping from damping_ratio"
        )
    rows = [
        damping_from_ratio(K[i : i + 1, i : i + 1], Li[i : i + 1, i : i + 1], spec.damping_ratio)
        for i in range(task.dim)
    ]
    return np.diag([d[0, 0] for d in rows])


def law(spec: S.TaskSpec, override: str | None, D: object = None) -> Law:
    """The task's law: the run's override ("id"; "mptc"/"pdplus" give MPTC), else the file's;
    ``D`` the damping (default: the file's ``D``)."""
    D = spec.D if D is None else D
    if override == "id" or (override is None and spec.law == "id"):
        g = spec.id_gains
        return IDLaw(spec.K, D, None if g is None else g.kp, None if g is None else g.kd)
    return MPTCLaw(spec.K, D)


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


def vector_reference(
    spec: object,
    at_ref: np.ndarray,
    at_init: np.ndarray,
    file: str,
    key: str,
    unset: str = "reference",
) -> refs.VectorReference:
    """A VectorReference from its spec; "reference"/"initial" resolve to the given values,
    a value the file does not give to ``unset`` (:func:`unset_target`)."""
    n = at_ref.size
    if isinstance(spec, S.ConstantRef):
        val = resolve(spec.value, at_ref, at_init, n, file, f"{key}.value", unset)
        if spec.offset is not None:
            val = val + sized(spec.offset, n, file, f"{key}.offset")
        return refs.Constant(val)
    if isinstance(spec, S.MinJerkRef):
        start = resolve(spec.start, at_ref, at_init, n, file, f"{key}.start")
        goal = sized(spec.goal, n, file, f"{key}.goal")
        return refs.MinimumJerk(
            start, start + goal if spec.goal_is_offset else goal, spec.t_start, spec.duration
        )
    assert isinstance(spec, S.SineRef)
    off = resolve(spec.offset, at_ref, at_init, n, file, f"{key}.offset", unset)
    with at_key(file, key):
        return refs.Sinusoid(off, spec.amplitude, spec.frequency, spec.phase, spec.ramp)


#: a floating robot's Cartesian / CoM target this far [m] from where it starts, by an
#: explicit "reference", is warned about (it pulls the robot there from the first tick)
TARGET_WARN_DISTANCE = 0.01


def unset_target(model: RobotModel, initial: S.InitialState) -> str:
    """What a Cartesian or CoM target the file does not give is (:data:`S.UNSET_TARGET`):
    "initial" for a floating base that ``initial_state`` places (``q_offset``,
    ``on_ground``, ``base_rpy``: its reference posture may hang in the air, legs straight), else
    "reference" (a fixed base regulates back to the posture; a floating one started at its
    reference, or released from a ``q`` of its own, targets the reference)."""
    placed = initial.on_ground or initial.q_offset is not None or initial.base_rpy is not None
    return "initial" if model.floating_base and placed else "reference"


def _warn_far_target(name: str, given: object, target: np.ndarray, at_init: np.ndarray) -> None:
    """Warn when an explicit "reference" puts a floating robot's target far from its start."""
    if given != "reference":
        return
    d = float(np.linalg.norm(np.asarray(target) - at_init))
    if d > TARGET_WARN_DISTANCE:
        warnings.warn(
            f"task {name!r}: its target (the reference posture) is {100 * d:.1f} cm from "
            "where the robot starts (initial_state); write 'initial' (or leave the value "
            "out) to hold the start",
            stacklevel=3,
        )


def reference_anchors(
    spec: S.TaskSpec, model: RobotModel, q0: np.ndarray
) -> tuple[np.ndarray, np.ndarray] | None:
    """(value at the reference posture, value at ``q0``) of the quantity a task's vector
    reference sets: joint angles [rad], CoM [m] or frame position [m] (world); None for
    tasks without a vector reference."""
    if isinstance(spec, S.JointTaskSpec):
        _, vi = model.joint_indices(expand_joints(spec.joints, model))
        vi = vi - model.n_base
        return model.joint_positions(model.q_reference)[vi], model.joint_positions(q0)[vi]
    if isinstance(spec, S.CoMTaskSpec):
        return model.com_at(model.q_reference), model.com_at(q0)
    if isinstance(spec, S.CartesianTaskSpec):
        fid = model.frame_id(spec.frame)
        return (
            model.placement_at(fid, model.q_reference).translation,
            model.placement_at(fid, q0).translation,
        )
    return None


def _given(spec: object) -> object:
    """The anchor a vector reference's file gives ("reference", "initial", numbers or None)."""
    if isinstance(spec, S.ConstantRef):
        return spec.value
    if isinstance(spec, S.SineRef):
        return spec.offset
    return getattr(spec, "start", None)


def build_task(
    spec: S.TaskSpec,
    model: RobotModel,
    q0: np.ndarray,
    key: str,
    file: str,
    walk: Walk | None = None,
    unset: str = "reference",
) -> Task:
    """One task of key ``key`` (``tasks[i] (name)``); foot, DCM and heading-following tasks
    need ``walk``; ``unset``: what an unset Cartesian or CoM target is."""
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
        task = JointTask(model, expand_joints(spec.joints, model), name=spec.name)
        at_ref, at_init = task.positions(model, model.q_reference), task.positions(model, q0)
        task.set_reference(
            vector_reference(spec.reference, at_ref, at_init, file, f"{key}.reference")
        )
        return task
    if isinstance(spec, S.CoMTaskSpec):
        c_ref, c_init = model.com_at(model.q_reference), model.com_at(q0)
        ref = vector_reference(spec.reference, c_ref, c_init, file, f"{key}.reference", unset)
        if model.floating_base:
            _warn_far_target(spec.name, _given(spec.reference), c_ref, c_init)
        return CoMTask(model, ref, spec.axes, name=spec.name)
    if isinstance(spec, S.AngularMomentumTaskSpec):
        return AngularMomentumTask(model, name=spec.name)
    assert isinstance(spec, S.CartesianTaskSpec)
    return _cartesian_task(spec, model, q0, key, file, walk, unset)


def _cartesian_task(
    spec: S.CartesianTaskSpec,
    model: RobotModel,
    q0: np.ndarray,
    key: str,
    file: str,
    walk: Walk | None,
    unset: str = "reference",
) -> CartesianTask:
    """A Cartesian task: position reference [m] and orientation R_ref = exp(axis angle(t)) R0
    (or the walk's heading), R0 from rpy [rad] or the frame at the reference / initial state."""
    fid = model.frame_id(spec.frame)
    at_ref, at_init = model.placement_at(fid, model.q_reference), model.placement_at(fid, q0)
    pos = vector_reference(
        spec.position, at_ref.translation, at_init.translation, file, f"{key}.position", unset
    )
    if model.floating_base:
        _warn_far_target(spec.name, _given(spec.position), at_ref.translation, at_init.translation)
    o = spec.orientation
    rpy = unset if o.rpy is None else o.rpy
    if rpy == "reference":
        R0 = at_ref.rotation.copy()
    elif rpy == "initial":
        R0 = at_init.rotation.copy()
    else:
        R0 = refs.rpy_to_matrix(sized(rpy, 3, file, f"{key}.orientation.rpy"))
    if o.rpy_offset is not None:
        R0 = refs.rpy_to_matrix(sized(o.rpy_offset, 3, file, f"{key}.orientation.rpy_offset")) @ R0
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
