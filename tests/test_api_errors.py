"""Issue 12, Python API: bad arguments give an mptc error naming the argument and what is
expected (never a ZeroDivisionError, IndexError, numpy TypeError or Boost.Python error)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from mptc import (
    CartesianTask,
    Controller,
    IDLaw,
    JointTask,
    MPTCLaw,
    PostureTask,
    TaskStack,
    errors,
    fully_coupled,
    fully_decoupled,
    robots,
)
from mptc.contacts import PointContact, SurfaceContact
from mptc.granularity import with_law
from mptc.references import MinimumJerk, OrientationReference, Sinusoid


def _ctrl(model):
    stack = TaskStack(model)
    stack.add(PostureTask(model), MPTCLaw(50.0, 5.0))
    return Controller(stack)


# ----------------------------------------------------------------------------- references
@pytest.mark.parametrize("duration", [1e-300, 1e-12, 0.0, -1.0, np.nan, np.inf, "1", None, True])
def test_min_jerk_degenerate_duration(duration):
    with pytest.raises(errors.TaskReferenceError, match="min_jerk duration"):
        MinimumJerk([0.0], [1.0], 0.0, duration)


@pytest.mark.parametrize("t_start", [np.nan, np.inf, "0", None])
def test_min_jerk_bad_start_time(t_start):
    with pytest.raises(errors.TaskReferenceError, match="min_jerk t_start"):
        MinimumJerk([0.0], [1.0], t_start, 1.0)


def test_min_jerk_shortest_duration_is_finite():
    ref = MinimumJerk([0.0], [1.0], 0.0, 1e-9)
    for t in (0.0, 2.5e-10, 5e-10, 1e-9):
        assert all(np.isfinite(a).all() for a in ref(t))


@pytest.mark.parametrize("ramp", [1e-300, 1e-12, -1.0, np.nan, np.inf, "0.5", None])
def test_sine_degenerate_ramp(ramp):
    with pytest.raises(errors.TaskReferenceError, match="sine ramp"):
        Sinusoid([0.0], [1.0], [1.0], ramp=ramp)


def test_sine_zero_ramp_is_allowed():
    assert all(np.isfinite(a).all() for a in Sinusoid([0.0], [1.0], [1.0], ramp=0)(1e-300))


@pytest.mark.parametrize(
    "arg,value", [("offset", "a"), ("amplitude", "1"), ("frequency", None), ("phase", 1j)]
)
def test_sine_non_numeric_vectors(arg, value):
    kw = {"offset": [0.0], "amplitude": [1.0], "frequency": [1.0], "phase": 0.0}
    kw[arg] = value
    with pytest.raises(errors.TaskReferenceError, match=f"sine {arg}"):
        Sinusoid(**kw)


@pytest.mark.parametrize("R0", ["eye", None, np.full((3, 3), np.nan), -np.eye(3)])
def test_orientation_reference_not_a_rotation(R0):
    with pytest.raises(errors.TaskReferenceError, match="rotation matrix"):
        OrientationReference(R0)


def test_orientation_angle_must_be_a_scalar_reference():
    with pytest.raises(errors.TaskReferenceError, match="angle"):
        OrientationReference(np.eye(3), axis=[0, 0, 1], angle=0.5)  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- granularity
@pytest.mark.parametrize("fn", [fully_coupled, fully_decoupled, lambda s: with_law(s, "id")])
def test_granularity_of_an_empty_stack(panda, fn):
    with pytest.raises(errors.ConfigurationError, match="no tasks"):
        fn(TaskStack(panda))


def test_granularity_needs_a_stack():
    with pytest.raises(errors.ConfigurationError, match="must be a TaskStack"):
        fully_coupled([])  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- time
@pytest.mark.parametrize("t", [None, np.nan, np.inf, -np.inf, "0.0", [0.0], True])
def test_compute_bad_time(panda, t):
    ctrl = _ctrl(panda)
    with pytest.raises(errors.StateError, match="t must be a finite time"):
        ctrl.compute(panda.q_reference, np.zeros(panda.nv), t=t)


@pytest.mark.parametrize("t", [0, np.float32(0.5), np.int64(2), 1e9])
def test_compute_numeric_times_are_accepted(panda, t):
    res = _ctrl(panda).compute(panda.q_reference, np.zeros(panda.nv), t=t)
    assert isinstance(res.t, float) and np.isfinite(res.tau).all()


# ----------------------------------------------------------------------------- weights, gains
@pytest.mark.parametrize("weight", ["1", None, [1.0], np.ones(1), True, 1j])
def test_non_numeric_weight(panda, weight):
    stack = TaskStack(panda)
    with pytest.raises(errors.GainError, match="weight psi"):
        stack.add(PostureTask(panda), MPTCLaw(10.0, 1.0), weight=weight)
    assert not stack.entries


@pytest.mark.parametrize("param", ["K", "D"])
@pytest.mark.parametrize("value", ["10", "a", None, ["1", "2"], 1j, [1.0, None, 1.0]])
def test_gains_given_as_strings_or_none(panda, param, value):
    gains: dict[str, object] = {"K": 100.0, "D": 10.0}
    gains[param] = value
    task = CartesianTask(panda, "panda_hand", axes=["x", "y", "z"], name="hand_pos")
    with pytest.raises(errors.GainError, match=rf"hand_pos.*{param} \("):
        TaskStack(panda).add(task, MPTCLaw(**gains))


@pytest.mark.parametrize("param", ["kp", "kd"])
def test_id_gains_given_as_strings(panda, param):
    gains: dict[str, object] = {"kp": 10.0, "kd": 2.0}
    gains[param] = "5"
    with pytest.raises(errors.GainError, match=param):
        TaskStack(panda).add(PostureTask(panda), IDLaw(10.0, 1.0, **gains))


def test_numeric_gain_types_are_accepted(panda):
    stack = TaskStack(panda)
    stack.add(PostureTask(panda), MPTCLaw(np.int64(10), [1] * 7), weight=np.float32(2.0))
    assert stack.entries[0].law.K[0, 0] == 10.0


@pytest.mark.parametrize("W", ["pwow!", [["a"]], np.full((7, 7), np.nan), "W"])
def test_bad_user_weighting(panda, W):
    with pytest.raises((errors.GainError, errors.ConfigurationError), match="weighting"):
        TaskStack(panda, weighting=W)


def test_task_must_be_a_task(panda):
    with pytest.raises(errors.ConfigurationError, match="task must be an mptc Task"):
        TaskStack(panda).add("posture", MPTCLaw(1.0, 1.0))  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- frames, joints
@pytest.mark.parametrize("frame", [None, 3, b"panda_hand", ["panda_hand"]])
def test_cartesian_task_frame_not_a_name(panda, frame):
    with pytest.raises(errors.TaskReferenceError, match="frame must be a frame name"):
        CartesianTask(panda, frame)


def test_cartesian_task_axes_as_one_string(panda):
    assert CartesianTask(panda, "panda_hand", axes="z").dim == 1
    with pytest.raises(errors.TaskReferenceError, match="axes"):
        CartesianTask(panda, "panda_hand", axes="xyz")


@pytest.mark.parametrize("frame", [None, 3, b"left_sole_link"])
def test_contact_frame_not_a_name(load_robot, frame):
    model = load_robot("talos")
    with pytest.raises(errors.ConfigurationError, match="frame must be a frame name"):
        SurfaceContact(model, frame, 0.2, 0.1)
    with pytest.raises(errors.ConfigurationError, match="frame must be a frame name"):
        PointContact(model, frame)


@pytest.mark.parametrize("arg", ["mu", "f_min", "f_max", "f_ramp", "length", "width"])
def test_contact_numbers_given_as_strings(load_robot, arg):
    model = load_robot("talos")
    kw: dict[str, object] = {"length": 0.2, "width": 0.1}
    kw[arg] = "1"
    with pytest.raises(errors.ConfigurationError, match=f"{arg} must be a number"):
        SurfaceContact(model, "left_sole_link", **kw)  # type: ignore[arg-type]


def test_frame_id_of_a_non_string(panda):
    with pytest.raises(errors.ModelError, match="frame is given by its name"):
        panda.frame_id(None)  # type: ignore[arg-type]


@pytest.mark.parametrize("joints", ["panda_joint1", [None], [1, 2]])
def test_joint_task_joints_not_names(panda, joints):
    with pytest.raises(errors.TaskReferenceError, match="joints must be a list of joint names"):
        JointTask(panda, joints)


# ----------------------------------------------------------------------------- state
@pytest.mark.parametrize("which", ["q", "v"])
@pytest.mark.parametrize(
    "make",
    [
        lambda x: x.astype(complex),
        lambda x: x.astype(str),
        lambda x: [None] * x.size,
        lambda x: "0" * x.size,
        lambda x: None,
        lambda x: x.astype(bool),
    ],
    ids=["complex", "str", "none-list", "string", "none", "bool"],
)
def test_state_of_the_wrong_dtype(panda, which, make):
    q, v = panda.q_reference.copy(), np.zeros(panda.nv)
    args = {"q": q, "v": v}
    args[which] = make(args[which])
    with pytest.raises(errors.StateError, match=rf"{which} must be a real vector"):
        _ctrl(panda).compute(args["q"], args["v"], t=0.0)


@pytest.mark.parametrize("which", ["q", "v"])
@pytest.mark.parametrize("shape", [(3,), (1, 7), (8,), ()])
def test_state_of_the_wrong_size(panda, which, shape):
    args = {"q": panda.q_reference.copy(), "v": np.zeros(panda.nv)}
    args[which] = np.zeros(shape)
    with pytest.raises(errors.StateError, match=rf"{which} must have size"):
        _ctrl(panda).compute(args["q"], args["v"], t=0.0)


def test_integer_and_list_states_are_accepted(panda):
    res = _ctrl(panda).compute(panda.q_reference.tolist(), np.zeros(panda.nv, dtype=int))
    assert np.isfinite(res.tau).all()


@pytest.mark.parametrize(
    "arg,value", [("target", np.nan), ("t0", np.nan), ("duration", np.nan), ("duration", "1")]
)
def test_contact_ramp_with_a_bad_number(load_robot, arg, value):
    model = load_robot("talos")
    contact = SurfaceContact(model, "left_sole_link", 0.2, 0.1)
    kw: dict[str, object] = {"target": 0.0, "t0": 0.0, "duration": 0.5}
    kw[arg] = value
    with pytest.raises(errors.ConfigurationError, match=arg):
        contact.ramp_to(**kw)  # type: ignore[arg-type]
    assert contact.activation(0.25) == 1.0  # unchanged


@pytest.mark.parametrize("arg", ["position", "orientation"])
def test_cartesian_references_of_the_wrong_kind(panda, arg):
    kw: dict[str, object] = {arg: np.zeros(3) if arg == "position" else np.eye(3)}
    with pytest.raises(errors.TaskReferenceError, match=f"{arg} must be"):
        CartesianTask(panda, "panda_hand", **kw)  # type: ignore[arg-type]


def test_dcm_gain_given_as_a_string(load_robot):
    from mptc.tasks.dcm import DCMTask

    with pytest.raises(errors.ConfigurationError, match="k_xi must be a number"):
        DCMTask(load_robot("talos"), plan=None, k_xi="3")  # type: ignore[arg-type]


# issue 19 item 10: numpy values wherever numbers and lists are taken; typed errors otherwise
def test_numpy_zero_d_arrays_and_name_arrays_are_accepted(panda):
    stack = TaskStack(panda)
    stack.add(PostureTask(panda), MPTCLaw(50.0, 5.0), np.array(0.5))
    stack.add(CartesianTask(panda, "panda_hand", np.array(["x", "y"]), name="hand"), MPTCLaw(1, 1))
    stack.add(JointTask(panda, np.array(panda.joint_names[:2]), name="j"), MPTCLaw(1, 1))
    res = Controller(stack).compute(panda.q_reference, np.zeros(panda.nv), np.array(0.25))
    assert np.isfinite(res.tau).all() and stack.entries[0].weight == 0.5


@pytest.mark.parametrize("kind", ["out", "record", "video"])
@pytest.mark.parametrize("value", [1, 2.5, [None], ["runs/a"]])
def test_run_scenario_outputs_that_are_not_paths_are_typed_errors(kind, value):
    import mptc

    with pytest.raises(errors.OutputPathError, match=f"{kind}=.*not a path"):
        mptc.run_scenario("fixed-base-conflicting", {"duration": 0.01}, **{kind: value})


# --------------------------------------------------------- odd types at the entry points
# issue 19 leftovers: robots.load(None) (and any non-text, non-path) raised TypeError;
# load_campaign the same; run_scenario(controller=0) ran the file's controller silently

#: values of the wrong type for a name, a path or a flag (numpy arrays and scalars too)
ODD = st.one_of(
    st.none(),
    st.integers(),
    st.floats(),
    st.lists(st.integers(), max_size=3),
    st.lists(st.text(max_size=5), min_size=1, max_size=2),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
    st.binary(max_size=8),
    st.builds(np.array, st.lists(st.floats(allow_nan=False), max_size=3)),
    st.sampled_from([np.array("panda"), np.float64(1.0), np.int64(2), (1,), object()]),
)


@pytest.mark.parametrize("value", [None, 3, ["panda"], b"panda", np.array("panda")])
def test_robots_load_of_a_non_name_says_what_to_pass(value):
    with pytest.raises(errors.UnknownRobotError, match="built-in robot name .*panda.*pathlib"):
        robots.load(value)  # type: ignore[arg-type]


@given(value=ODD)
def test_entry_points_refuse_odd_types_with_typed_errors(value):
    """robots.load, the scenario and campaign loaders, load_run and run_scenario's scenario
    argument: a typed error (never TypeError, AttributeError ...) for anything that is no
    name, path or mapping."""
    import mptc
    from mptc.scenarios import loader
    from mptc.sweep import load_campaign

    calls = [robots.load, load_campaign, mptc.load_run]
    if not isinstance(value, dict):  # a mapping is a scenario: its missing keys are refused
        calls += [loader.load, lambda x: mptc.run_scenario(x, {"duration": 0.01})]
    for call in calls:
        with pytest.raises(errors.MptcError):
            call(value)


@given(value=ODD, key=st.sampled_from(["controller", "weighting", "progress", "plots"]))
def test_run_scenario_options_of_the_wrong_type_are_typed_errors(value, key):
    import mptc

    if key in ("controller", "weighting"):
        assume(value is not None)  # None: the file's
    with pytest.raises(errors.ConfigurationError, match=f"run_scenario {key}"):
        mptc.run_scenario("fixed-base-conflicting", {"duration": 0.01}, **{key: value})


def test_robots_load_floating_base_must_be_a_bool():
    with pytest.raises(errors.ModelError, match="floating_base is True or False"):
        robots.load("panda", floating_base="no")  # type: ignore[arg-type]
    assert robots.load("panda", floating_base=np.bool_(False)).nq == robots.load("panda").nq
