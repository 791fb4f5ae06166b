"""The compiled backend's model stage (mptc.dynamics.DynamicsPass) against model.update: the
same torques tick after tick, also when the stack asks for a frame the pass was not built for."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from mptc import CartesianTask, MPTCLaw, PostureTask, TaskStack, backends, dynamics, robots
from mptc.contacts import SurfaceContact
from mptc.controller import Controller, QPController
from mptc.tasks import CoMTask

pytestmark = pytest.mark.skipif(
    not (dynamics.available() and backends.compiled_available()),
    reason=f"compiled dynamics pass not usable: {dynamics.status()}",
)


def _states(model, rng, n):
    for _ in range(n):
        q = pin.integrate(model.model, model.q_reference, 0.05 * rng.standard_normal(model.nv))
        yield q, 0.5 * rng.standard_normal(model.nv)


def _talos_stack(model):
    s = TaskStack(model)
    s.add(CoMTask(model), MPTCLaw(3000, 1000), 10.0)
    s.add(PostureTask(model), MPTCLaw(50, 5), 0.1)
    for side in ("left", "right"):
        s.add(CartesianTask(model, f"{side}_sole_link", name=f"{side}_foot"), MPTCLaw(3000, 300))
    return s


def test_compiled_pass_gives_the_python_pass_torques_tick_after_tick(rng):
    a, b = robots.load("talos"), robots.load("talos")
    contacts = lambda m: [  # noqa: E731
        SurfaceContact(m, f"{s}_sole_link", 0.18, 0.11, name=s) for s in ("left", "right")
    ]
    fast = QPController(_talos_stack(a), contacts(a), tick_backend="compiled")
    ref = QPController(_talos_stack(b), contacts(b), tick_backend="numpy")
    assert fast.dynamics_pass is not None and ref.dynamics_pass is None
    for i, (q, v) in enumerate(_states(a, rng, 6)):
        ra, rb = fast.compute(q, v, 1e-3 * i), ref.compute(q, v, 1e-3 * i)
        assert ra.status == rb.status
        np.testing.assert_allclose(ra.tau, rb.tau, rtol=1e-9, atol=1e-9 * np.abs(rb.tau).max())
        np.testing.assert_array_equal(a.terms.Minv, b.terms.Minv)
    assert fast.dynamics_pass._dyn is not None  # the ticks after the first ran compiled
    assert a.frame_misses == 0


def test_a_frame_added_to_the_stack_later_is_answered_and_learned(rng):
    model = robots.load("talos_left_leg")
    stack = TaskStack(model)
    stack.add(PostureTask(model), MPTCLaw(50, 5))
    ctrl = Controller(stack, backend="compiled")
    states = list(_states(model, rng, 4))
    for q, v in states[:2]:
        ctrl.compute(q, v)
    assert ctrl.dynamics_pass._dyn is not None
    foot = CartesianTask(model, model.frame_names[-1], axes=["x", "y", "z"], name="foot")
    stack.add(foot, MPTCLaw(300, 30))
    q, v = states[2]
    res = ctrl.compute(q, v)  # a compiled tick: the new frame is a miss, answered exactly
    assert model.frame_misses == 1
    want = model.placement_at(foot.frame_id, q).translation
    np.testing.assert_allclose(foot.position(0.0)[0] - res.task("foot").ev.x_err, want, atol=1e-12)
    ctrl.compute(*states[3])  # learning tick (Python pass), then compiled with the frame
    ctrl.compute(*states[0])
    assert foot.frame_id in ctrl.dynamics_pass._lwa and model.frame_misses == 1


def test_add_frame_rebuilds_the_pass(rng):
    model = robots.load("talos_left_leg")
    stack = TaskStack(model)
    stack.add(PostureTask(model), MPTCLaw(50, 5))
    ctrl = Controller(stack, backend="compiled")
    for q, v in _states(model, rng, 2):
        ctrl.compute(q, v)
    first = ctrl.dynamics_pass._dyn
    fid = model.add_frame("tool", model.frame_names[-1], pin.SE3(np.eye(3), np.array([0, 0, 0.1])))
    stack.add(CartesianTask(model, "tool", axes=["z"]), MPTCLaw(100, 10))
    for q, v in _states(model, rng, 3):
        res = ctrl.compute(q, v)
        assert np.isfinite(res.tau).all()
    assert ctrl.dynamics_pass._dyn is not first and fid in ctrl.dynamics_pass._lwa


def test_the_switch_turns_the_pass_off(monkeypatch):
    monkeypatch.setenv("MPTC_DYNAMICS", "0")
    model = robots.load("talos_left_leg")
    stack = TaskStack(model)
    stack.add(PostureTask(model), MPTCLaw(50, 5))
    assert Controller(stack, backend="compiled").dynamics_pass is None


def test_a_user_quadruped_from_a_file_runs_the_same_on_both_backends(rng):
    """example-robot-data's A1 (not a built-in robot), free flyer added, four point feet: the
    compiled backend (dynamics pass included) gives the numpy backend's commands."""
    from mptc import RobotModel
    from mptc.contacts import PointContact
    from mptc.robots import resolve_path

    urdf = resolve_path("example-robot-data/a1_description/urdf/a1.urdf")
    m = RobotModel.from_urdf(str(urdf), floating_base=True)
    feet = [f for f in m.frame_names if f.endswith("_foot")]
    assert len(feet) == 4

    def make(backend):
        s = TaskStack(m)
        s.add(CoMTask(m), MPTCLaw(500, 50), 10.0)
        s.add(PostureTask(m), MPTCLaw(20, 2), 0.1)
        return QPController(s, [PointContact(m, f, name=f) for f in feet], tick_backend=backend)

    fast, ref = make("compiled"), make("numpy")
    for i in range(6):
        q = pin.integrate(m.model, pin.neutral(m.model), 0.02 * rng.standard_normal(m.nv))
        v = 0.1 * rng.standard_normal(m.nv)
        a, b = fast.compute(q, v, 1e-3 * i), ref.compute(q, v, 1e-3 * i)
        assert a.status == b.status
        np.testing.assert_allclose(a.tau, b.tau, rtol=1e-6, atol=1e-6 * np.abs(b.tau).max())
    assert fast.dynamics_pass._dyn is not None
