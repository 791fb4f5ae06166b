"""The compiled backend's stage 1 (issue 20): ``mptc._dynamics`` writes the rows of the
built-in task kinds inside its dynamics call (``Task.compiled_rows``); every kind, row layout
and reference must give the rows of its ``write_rows`` (the numpy backend's), and tasks
without compiled rows (DCM, granularity row tasks, a user's task) are written by Python into
the same buffers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from mptc import (
    CartesianTask,
    Controller,
    IDLaw,
    JointTask,
    MPTCLaw,
    PostureTask,
    TaskStack,
    dynamics,
    robots,
)
from mptc.contacts import SurfaceContact
from mptc.controller import QPController
from mptc.errors import TaskReferenceError
from mptc.granularity import fully_decoupled
from mptc.model import RobotModel
from mptc.references import Constant, MinimumJerk, VectorReference
from mptc.tasks import AngularMomentumTask, CoMTask
from mptc.tasks.base import RowBuffers, Task
from mptc.tasks.dcm import DCMTask

pytestmark = pytest.mark.skipif(not dynamics.available(), reason="mptc._dynamics not built")

ROW_FIELDS = ("x_err", "xd_err", "xd_ref", "xdd_ref", "J", "Jdot")
MIXED_URDF = Path(__file__).parent / "data" / "mixed_joints.urdf"


class _Plan:
    """A DCM plan standing still at a point (DCMTask's protocol)."""

    b = 0.3

    def dcm(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        return np.array([0.01, 0.0, 0.9]), np.zeros(3)

    def vrp(self, t: float) -> np.ndarray:
        return np.array([0.0, 0.0, 0.9])


class _Lift(Task):
    """A user's task (no compiled rows): the z of one frame."""

    def __init__(self, model: RobotModel, frame: str) -> None:
        self.name, self.dim, self.fid = "lift", 1, model.frame_id(frame)

    def write_rows(self, model: RobotModel, t: float, out: RowBuffers) -> None:
        ft = model.frame(self.fid)
        z = np.array([1.0 - ft.placement.translation[2]])
        out.add(z, np.zeros(1), np.zeros(1), ft.J[2:3], ft.Jdot[2:3])


class _OffsetFoot(CartesianTask):
    """A user's subclass that rewrites write_rows alone (a 1 cm offset of the target)."""

    def write_rows(self, model: RobotModel, t: float, out: RowBuffers) -> None:
        super().write_rows(model, t, out)
        out.x_err[-1] = out.x_err[-1] + 0.01  # its position rows: the last piece


def _talos_stack(model: RobotModel, extra: bool) -> TaskStack:
    q0 = model.q_reference
    s = TaskStack(model, "pwow")
    s.add(CoMTask(model), MPTCLaw(300, 60), 10.0)
    s.add(CoMTask(model, axes=["x", "z"], name="com_xz"), MPTCLaw(100, 20), 1.0)
    s.add(AngularMomentumTask(model, reference=Constant([0.3, -0.2, 0.1])), IDLaw(1, 5, kp=1, kd=5))
    s.add(CartesianTask(model, "torso_2_link", axes=["rx", "ry", "rz"], name="torso"),
          MPTCLaw(300, 40))  # fmt: skip
    s.add(CartesianTask(model, "left_sole_link", name="lf"), MPTCLaw(1000, 60), 100.0)
    s.add(CartesianTask(model, "right_sole_link", axes=["x", "y", "z"], name="rf_pos"),
          MPTCLaw(1000, 60))  # fmt: skip
    s.add(CartesianTask(model, "gripper_left_base_link", axes=["x", "rz"], name="hand_xrz"),
          MPTCLaw(50, 5))  # fmt: skip
    joints = model.joint_names[:4]
    start = model.joint_positions(q0)[:4]
    s.add(JointTask(model, joints, MinimumJerk(start, start + 0.2, 0.0, 1.0), name="legj"),
          MPTCLaw(80, 8))  # fmt: skip
    s.add(PostureTask(model), MPTCLaw(50, 5), 0.1)
    if extra:  # tasks without compiled rows, between and after the built-in ones
        s.add(DCMTask(model, _Plan(), k_xi=2.0), IDLaw(1, 1, kp=1, kd=1))
        s.add(_Lift(model, "torso_2_link"), MPTCLaw(20, 4))
        s.add(_OffsetFoot(model, "right_sole_link", axes=["x", "y", "z"], name="rf_off"),
              MPTCLaw(100, 20))  # fmt: skip
    return s


def _controller(stack: TaskStack, backend: str) -> Controller:
    """The pseudo-inverse for a fixed base, the QP over two sole contacts for Talos."""
    model = stack.model
    if not model.floating_base:
        return Controller(stack, backend=backend)
    soles = [SurfaceContact(model, f"{s}_sole_link", 0.18, 0.11) for s in ("left", "right")]
    return QPController(stack, soles, tick_backend=backend)


def _two_ticks(stack: TaskStack, q: np.ndarray, v: np.ndarray, t: float):
    """Results of the compiled and the numpy controller at (q, v, t); the compiled one has
    learned its frames on a first tick."""
    comp, ref = _controller(stack, "compiled"), _controller(stack, "numpy")
    comp.compute(q, v, t)  # the learning tick (Python pass)
    return comp, comp.compute(q, v, t), ref.compute(q, v, t)


def _assert_same_rows(a, b, tol: float = 1e-12) -> None:
    for f in ROW_FIELDS:
        x, y = getattr(a, f), getattr(b, f)
        scale = max(1.0, float(np.abs(y).max()))
        assert np.abs(x - y).max() <= tol * scale, f


@pytest.mark.parametrize("extra", [False, True], ids=["built-in", "with-python-tasks"])
def test_compiled_rows_equal_write_rows_on_talos(extra: bool) -> None:
    model = robots.load("talos")
    rng = np.random.default_rng(3)
    stack = _talos_stack(model, extra)
    for _ in range(3):
        q = pin.integrate(model.model, model.q_reference, 0.1 * rng.standard_normal(model.nv))
        v = 0.5 * rng.standard_normal(model.nv)
        t = float(rng.uniform(0.0, 1.2))
        comp, rc, rn = _two_ticks(stack, q, v, t)
        _assert_same_rows(rc.stacked_terms, rn.stacked_terms)
        scale = max(1.0, float(np.abs(rn.tau).max()))
        assert np.abs(rc.tau - rn.tau).max() <= 1e-8 * scale
    # the compiled pass did write the built-in tasks' rows, and only those
    dyn = comp.dynamics_pass
    _, rows = dyn.update_with_rows(q, v, stack.layout(), t)
    assert rows is not None
    written = list(rows.written)
    assert written[:9] == [True] * 9  # every built-in kind
    assert not extra or written[9:] == [False, False, False]  # DCM, a user's task, a subclass


def test_continuous_joints_wrap_in_the_compiled_rows() -> None:
    model = RobotModel.from_urdf(str(MIXED_URDF))
    stack = TaskStack(model, "pwow")
    names = model.joint_names
    stack.add(JointTask(model, names, Constant([3.0, 0.2, 0.05, -3.0]), name="all"),
              MPTCLaw(30, 6))  # fmt: skip
    for angle in (-3.1, 0.4, 3.1):  # across +-pi: the error wraps
        q = model.q_reference.copy()
        for k in np.flatnonzero(model.continuous):  # (cos, sin) pairs
            i = model.joint_indices([names[k]])[0][0]
            q[i], q[i + 1] = np.cos(angle), np.sin(angle)
        v = np.linspace(-0.3, 0.3, model.nv)
        _, rc, rn = _two_ticks(stack, q, v, 0.0)
        _assert_same_rows(rc.stacked_terms, rn.stacked_terms)
        assert np.abs(rc.stacked_terms.x_err).max() <= np.pi + 1e-12


def test_fully_decoupled_rows_fall_back_to_python() -> None:
    model = robots.load("talos_left_leg")
    s = TaskStack(model, "pwow")
    s.add(JointTask(model, model.joint_names[:3], name="A"), MPTCLaw(300, 30))
    s.add(CartesianTask(model, "left_sole_link", name="foot"), MPTCLaw(2000, 100))
    fd = fully_decoupled(s)
    rng = np.random.default_rng(5)
    q = model.q_reference + 0.2 * rng.standard_normal(model.nq)
    v = rng.standard_normal(model.nv)
    _, rc, rn = _two_ticks(fd, q, v, 0.1)
    _assert_same_rows(rc.stacked_terms, rn.stacked_terms)


class _Wrong(VectorReference):
    """A reference whose value has the wrong size."""

    size = 3

    def __call__(self, t: float):
        return np.zeros(2), np.zeros(3), np.zeros(3)


def test_a_reference_of_the_wrong_size_is_named() -> None:
    model = robots.load("talos")
    s = TaskStack(model, "pwow")
    s.add(CoMTask(model, reference=Constant(np.zeros(3)), name="com"), MPTCLaw(100, 20))
    s.add(PostureTask(model), MPTCLaw(50, 5), 0.1)
    ctrl = _controller(s, "compiled")
    ctrl.compute(model.q_reference, np.zeros(model.nv), 0.0)
    s.entry("com").task.reference = _Wrong()
    with pytest.raises(TaskReferenceError, match="'com'.*gave 8 numbers.*needs 9"):
        ctrl.compute(model.q_reference, np.zeros(model.nv), 0.001)


def test_set_rows_refuses_inconsistent_items() -> None:
    model = robots.load("talos_left_leg")
    dyn = dynamics.for_robot(model, [model.frame_id("left_sole_link")])
    with pytest.raises(ValueError, match="outside the stack"):
        dyn.set_rows(2, [(0, 0, [0, 1, 2], -1, False, False, [7, 8, 9], [0, 1, 2], [0, 0, 0])])
    with pytest.raises(ValueError, match="not in frames_lwa"):
        dyn.set_rows(6, [(1, 0, [0, 1, 2, 3, 4, 5], 0, True, True, [], [], [])])
    with pytest.raises(ValueError, match="centroidal"):
        dyn.set_rows(3, [(2, 0, [0, 1, 2], -1, False, False, [], [], [])])
    with pytest.raises(ValueError, match="out of range"):
        dyn.set_rows(1, [(0, 0, [0], -1, False, False, [99], [0], [0])])
    dyn.set_rows(0, [])
    with pytest.raises(ValueError, match="refs"):
        dyn.update_rows(model.q_reference, np.zeros(model.nv), np.zeros(3))
