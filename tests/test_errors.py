"""Typed errors (mptc.errors), raised before any torque and saying what to do."""

from __future__ import annotations

import numpy as np
import pytest

from mptc import (
    CartesianTask,
    Controller,
    IDLaw,
    JointTask,
    MPTCLaw,
    PostureTask,
    TaskStack,
    errors,
    fully_decoupled,
    robots,
)
from mptc.references import Constant, OrientationReference


def _ok_stack(model):
    stack = TaskStack(model)
    stack.add(PostureTask(model), MPTCLaw(50.0, 5.0))
    return stack


def test_all_errors_derive_from_mptc_error():
    for cls in (
        errors.UnknownRobotError,
        errors.UnknownFrameError,
        errors.UnknownJointError,
        errors.GainError,
        errors.StateError,
        errors.ConfigurationError,
        errors.TaskReferenceError,
        errors.SolverError,
        errors.ModelError,
    ):
        assert issubclass(cls, errors.MptcError)


# ----------------------------------------------------------------------------- names
def test_unknown_frame_lists_valid_frames(panda):
    with pytest.raises(errors.UnknownFrameError) as info:
        CartesianTask(panda, "panda_gripper")
    msg = str(info.value)
    assert "'panda_gripper'" in msg and "valid frames" in msg
    for name in ("panda_hand", "panda_hand_tcp", "panda_link7"):
        assert name in msg
    assert set(info.value.valid) == set(panda.frame_names)
    with pytest.raises(errors.UnknownFrameError):
        panda.frame_id("nope")


def test_unknown_frame_message_points_at_the_intended_frame(talos_leg):
    """talos_left_leg keeps all 120 frames of the Talos tree: the one meant must be named in
    the message (a close-match hint), not lost behind an alphabetical cut-off."""
    with pytest.raises(errors.UnknownFrameError) as info:
        CartesianTask(talos_leg, "left_sole")
    msg = str(info.value)
    assert "'left_sole'" in msg
    assert "left_sole_link" in msg.split("valid frames")[0], "close match should be suggested first"
    assert set(info.value.valid) == set(talos_leg.frame_names)


def test_unknown_joint_lists_valid_joints(panda):
    with pytest.raises(errors.UnknownJointError) as info:
        JointTask(panda, ["panda_joint1", "panda_joint9"])
    msg = str(info.value)
    assert "panda_joint9" in msg and "panda_joint7" in msg
    # a finger joint was locked away by the reduced model: not a valid joint either
    with pytest.raises(errors.UnknownJointError):
        JointTask(panda, ["panda_finger_joint1"])


def test_unknown_robot_lists_builtins():
    with pytest.raises(errors.UnknownRobotError) as info:
        robots.load("talos_right_arm")
    msg = str(info.value)
    for name in ("talos", "talos_left_leg", "panda", "ur5"):
        assert name in msg


# ----------------------------------------------------------------------------- gains and weights
BAD_GAINS = [
    ("K", np.ones(4), "shape"),  # vector of the wrong length
    ("K", np.eye(2), "shape"),  # matrix of the wrong size
    ("K", -1.0, "positive definite"),
    ("K", 0.0, "positive definite"),  # K must be definite
    (
        "K",
        [[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        "positive definite",
    ),  # symmetric, indefinite
    ("K", [[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], "symmetric"),
    ("K", [1.0, np.nan, 1.0], "non-finite"),
    ("D", np.inf, "non-finite"),
    ("D", [1.0, -1.0, 1.0], "semi-definite"),
]


@pytest.mark.parametrize("param,value,why", BAD_GAINS)
@pytest.mark.filterwarnings(
    "ignore:invalid value encountered in multiply:RuntimeWarning"
)  # inf * eye
def test_bad_gain_names_task_and_parameter(panda, param, value, why):
    stack = TaskStack(panda)
    task = CartesianTask(panda, "panda_hand", axes=["x", "y", "z"], name="hand_pos")
    gains = {"K": 100.0, "D": 10.0}
    gains[param] = value
    with pytest.raises(errors.GainError) as info:
        stack.add(task, MPTCLaw(**gains))
    msg = str(info.value)
    assert "hand_pos" in msg and f"{param} (" in msg and why in msg
    assert not stack.entries, "a rejected task must not enter the stack"


def test_zero_damping_is_allowed(panda):
    stack = TaskStack(panda)
    stack.add(PostureTask(panda), MPTCLaw(10.0, 0.0))  # D only needs to be positive semi-definite


def test_bad_id_gains(panda):
    stack = TaskStack(panda)
    with pytest.raises(errors.GainError, match="both kp and kd"):
        stack.add(PostureTask(panda), IDLaw(10.0, 1.0, kp=5.0))
    with pytest.raises(errors.GainError, match="kp"):
        stack.add(PostureTask(panda), IDLaw(10.0, 1.0, kp=-5.0, kd=1.0))
    with pytest.raises(errors.GainError, match="kd"):
        stack.add(PostureTask(panda), IDLaw(10.0, 1.0, kp=5.0, kd=np.ones(3)))


@pytest.mark.parametrize("weight", [-1.0, 0.0, np.nan, np.inf])
def test_bad_weight(panda, weight):
    stack = TaskStack(panda)
    with pytest.raises(errors.GainError, match="weight"):
        stack.add(PostureTask(panda), MPTCLaw(10.0, 1.0), weight=weight)


def test_bad_user_weighting_shape(panda):
    stack = TaskStack(panda, weighting=np.eye(3))
    stack.add(PostureTask(panda), MPTCLaw(10.0, 1.0))
    with pytest.raises(errors.GainError, match="7x7"):
        Controller(stack).compute(panda.q_reference, np.zeros(panda.nv))


def test_unknown_weighting_and_duplicate_task(panda):
    with pytest.raises(errors.ConfigurationError, match="pwow"):
        TaskStack(panda, weighting="diagonal")
    stack = _ok_stack(panda)
    with pytest.raises(errors.ConfigurationError, match="posture"):
        stack.add(PostureTask(panda), MPTCLaw(10.0, 1.0))


def test_fully_decoupled_needs_diagonal_gains(panda):
    stack = TaskStack(panda)
    K = np.array([[100.0, 10.0, 0.0], [10.0, 100.0, 0.0], [0.0, 0.0, 100.0]])
    stack.add(
        CartesianTask(panda, "panda_hand", axes=["x", "y", "z"], name="pos"), MPTCLaw(K, 10.0)
    )
    with pytest.raises(errors.ConfigurationError, match="diagonal"):
        fully_decoupled(stack)


# ----------------------------------------------------------------------------- references
def test_bad_task_references(panda):
    with pytest.raises(errors.TaskReferenceError):
        JointTask(panda, ["panda_joint1", "panda_joint2"], reference=Constant([0.0, 0.0, 0.0]))
    with pytest.raises(errors.TaskReferenceError):
        JointTask(panda, [])
    with pytest.raises(errors.TaskReferenceError, match="axes"):
        CartesianTask(panda, "panda_hand", axes=["x", "w"])
    with pytest.raises(errors.TaskReferenceError, match="axes"):
        CartesianTask(panda, "panda_hand", axes=["x", "x"])
    with pytest.raises(errors.TaskReferenceError, match="rotation"):
        OrientationReference(2.0 * np.eye(3))


# ----------------------------------------------------------------------------- state
@pytest.mark.parametrize(
    "which,bad",
    [
        ("q", "short"),
        ("q", "long"),
        ("q", "nan"),
        ("q", "inf"),
        ("q", "matrix"),
        ("v", "short"),
        ("v", "nan"),
        ("v", "-inf"),
    ],
)
def test_bad_state(panda, which, bad):
    ctrl = Controller(_ok_stack(panda))
    q, v = panda.q_reference.copy(), np.zeros(panda.nv)
    x = q if which == "q" else v
    if bad == "short":
        x = x[:-1]
    elif bad == "long":
        x = np.concatenate((x, [0.0]))
    elif bad == "matrix":
        x = x[None, :]
    else:
        x = x.copy()
        x[2] = {"nan": np.nan, "inf": np.inf, "-inf": -np.inf}[bad]
    args = (x, v) if which == "q" else (q, x)
    with pytest.raises(errors.StateError) as info:
        ctrl.compute(*args)
    msg = str(info.value)
    assert which in msg
    if bad in ("nan", "inf", "-inf"):
        assert "[2]" in msg, "the message should name the offending index"


def test_bad_state_leaves_previous_tick_intact(panda):
    """A rejected state must not half-update the model (the last valid terms stay)."""
    ctrl = Controller(_ok_stack(panda))
    res = ctrl.compute(panda.q_reference, np.zeros(panda.nv))
    M_before = panda.terms.M.copy()
    with pytest.raises(errors.StateError):
        ctrl.compute(np.full(panda.nq, np.nan), np.zeros(panda.nv))
    assert np.array_equal(panda.terms.M, M_before)
    assert np.array_equal(panda.q, panda.q_reference)
    assert np.isfinite(res.tau).all()


def test_model_not_updated(panda):
    with pytest.raises(errors.StateError):
        panda.frame(panda.frame_id("panda_hand"))
    with pytest.raises(errors.ConfigurationError):
        _ok_stack(panda).evaluate(0.0)


# ----------------------------------------------------------------------------- configuration
def test_empty_stack(panda):
    ctrl = Controller(TaskStack(panda))
    with pytest.raises(errors.ConfigurationError, match="no tasks"):
        ctrl.compute(panda.q_reference, np.zeros(panda.nv))


def test_floating_base_rejected_by_pinv_controller(load_robot):
    model = load_robot("talos_legs")
    assert model.floating_base and model.nv == 18
    stack = TaskStack(model)
    stack.add(CartesianTask(model, "left_sole_link", name="lf"), MPTCLaw(1000.0, 100.0))
    with pytest.raises(errors.ConfigurationError, match="floating base"):
        Controller(stack)


def test_non_unit_base_quaternion(load_robot):
    model = load_robot("talos_legs")
    q = model.q_reference.copy()
    q[3:7] = [0.0, 0.0, 0.0, 2.0]
    with pytest.raises(errors.StateError, match="quaternion"):
        model.update(q, np.zeros(model.nv))
