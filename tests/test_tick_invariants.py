"""Invariants of the fast control tick (stacked evaluation, lazy fields, cached layout).

The tick evaluates all tasks' rows at once, builds per-task terms and the Lyapunov sample on
first access, computes M on first access and caches per-stack constants. These tests pin
down that none of that is observable: values equal the per-task formulation, results from
earlier ticks stay valid, stack edits take effect at the next tick. No timing here (see
bench/bench_tick.py).
"""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin
import pytest

import reference_formulas as rf
from conftest import ID_RTOL, assert_rel_close, random_states
from mptc import CartesianTask, Controller, JointTask, MPTCLaw, PostureTask, TaskStack, lyapunov
from mptc.errors import StateError
from mptc.tasks.base import RowBuffers, Task

EE = {"talos_left_leg": "left_sole_link", "panda": "panda_hand"}


def _stack(model, weighting="pwow"):
    j = model.joint_names
    s = TaskStack(model, weighting)
    s.add(
        CartesianTask(model, EE[model.name], name="ee"),
        MPTCLaw([1000.0] * 3 + [100.0] * 3, [60.0] * 3 + [10.0] * 3),
    )
    s.add(JointTask(model, j[:3], name="A"), MPTCLaw(300.0, [40.0, 20.0, 10.0]), weight=0.5)
    s.add(PostureTask(model), MPTCLaw(10.0, 1.0), weight=0.1)
    return s


def _lyap_fields(ly):
    return [
        np.atleast_1d(np.asarray(getattr(ly, f), float))
        for f in ("V_k", "psi", "V", "Vdot_des", "Vdot_cmd_err", "Vdot_cmd", "Vdot_k_cmd_err")
    ]


@pytest.mark.parametrize("weighting", ["pwow", "identity", "acceleration"])
def test_lazy_lyapunov_equals_per_task_formula(robot, rng, weighting):
    ctrl = Controller(_stack(robot, weighting))
    for q, v in random_states(robot, rng, 3):
        res = ctrl.compute(q, v, 0.1)
        ref = rf.commanded(res.tasks, res.tau)
        scale = max(abs(ref.Vdot_des), abs(ref.V), 1.0)
        for a, b in zip(_lyap_fields(res.lyapunov), _lyap_fields(ref), strict=True):
            assert_rel_close(a, b, ID_RTOL, scale=scale, what="stacked vs per-task Lyapunov")


def test_stacked_actual_rate_equals_per_task_formula(robot, rng):
    """The logged Vdot (lyapunov.actual_rate_stacked) equals the per-task formula, also with
    an ID task in the stack (its rows enter with the task's impedance, as in actual_rate)."""
    from mptc import IDLaw

    stack = _stack(robot)
    stack.add(JointTask(robot, robot.joint_names[-2:], name="id_rows"), IDLaw(50.0, 5.0), 0.3)
    ctrl = Controller(stack)
    for q, v in random_states(robot, rng, 3):
        res = ctrl.compute(q, v, 0.1)
        qdd = rng.standard_normal(robot.nv)
        ref = rf.actual_rate(res.tasks, qdd, v)
        got = lyapunov.actual_rate_stacked(res.stacked_terms, qdd, v)
        assert_rel_close(got, ref, ID_RTOL, scale=max(abs(ref), 1.0), what="stacked Vdot")


def test_results_of_earlier_ticks_stay_valid(robot, rng):
    """Keep a result, run more ticks, then read its lazy fields: they are of its own tick."""
    ctrl = Controller(_stack(robot))
    states = random_states(robot, rng, 4)
    kept = [ctrl.compute(q, v, 0.01 * i) for i, (q, v) in enumerate(states)]
    fresh = Controller(_stack(robot))
    for i, ((q, v), res) in enumerate(zip(states, kept, strict=True)):
        want = fresh.compute(q, v, 0.01 * i)
        want_ly, want_tasks = want.lyapunov, want.tasks  # eager reads, at that tick
        assert np.array_equal(res.tau, want.tau)
        for a, b in zip(_lyap_fields(res.lyapunov), _lyap_fields(want_ly), strict=True):
            assert np.array_equal(a, b)
        for ta, tb in zip(res.tasks, want_tasks, strict=True):
            for f in ("x_err", "xd_err", "J", "Jdot"):
                assert np.array_equal(getattr(ta.ev, f), getattr(tb.ev, f))
            for f in ("Mk", "T", "Ck", "Qv", "Li"):
                assert np.array_equal(getattr(ta.ts, f), getattr(tb.ts, f))
            assert np.array_equal(ta.f_des, tb.f_des)


def test_lyapunov_is_of_the_returned_torque_even_if_edited(panda, rng):
    ctrl = Controller(_stack(panda))
    q, v = random_states(panda, rng, 1)[0]
    res = ctrl.compute(q, v)
    want = rf.commanded(res.tasks, res.tau.copy())
    res.tau[:] = 0.0  # a caller clipping or zeroing the torque in place
    assert_rel_close(
        res.lyapunov.Vdot_cmd_err, want.Vdot_cmd_err, ID_RTOL, scale=max(abs(want.Vdot_des), 1.0)
    )


def test_stack_edits_take_effect_at_the_next_tick(panda, rng):
    s = _stack(panda)
    ctrl = Controller(s)
    q, v = random_states(panda, rng, 1)[0]
    ctrl.compute(q, v)
    s.entries[1].weight = 3.0
    s.entries[2].law = MPTCLaw(25.0, 2.0)
    s.entries[2].law.bind(s.entries[2].task.dim, s.entries[2].task.name)
    s.add(JointTask(panda, panda.joint_names[-2:], name="wrist"), MPTCLaw(5.0, 0.5))
    got = ctrl.compute(q, v).tau

    ref = TaskStack(panda)
    for e in s.entries:
        ref.add(e.task, e.law, e.weight)
    assert_rel_close(got, Controller(ref).compute(q, v).tau, 1e-12)


def test_gains_are_read_only(panda):
    law = MPTCLaw(np.diag([1.0, 2.0, 3.0]), 1.0)
    user_K = np.asarray(law._K)
    law.bind(3, "t")
    with pytest.raises(ValueError):
        law.K[0, 0] = 5.0
    assert user_K.flags.writeable, "the caller's own array must not be frozen"


class _WrappedJointTask(Task):
    """A user task that delegates its rows to another task."""

    def __init__(self, inner: JointTask) -> None:
        self.inner, self.name, self.dim = inner, inner.name + "_wrapped", inner.dim

    def write_rows(self, model, t, out: RowBuffers) -> None:
        self.inner.write_rows(model, t, out)


class _ShiftedJointTask(JointTask):
    """Overrides write_rows: the stack must use the subclass's rows."""

    def write_rows(self, model, t, out: RowBuffers) -> None:
        super().write_rows(model, t, out)
        out.x_err[-1] = out.x_err[-1] + 0.1


def test_generic_tasks_and_overridden_evaluate(talos_leg, rng):
    j = talos_leg.joint_names
    fast, generic = TaskStack(talos_leg), TaskStack(talos_leg)
    fast.add(JointTask(talos_leg, j[:3], name="A"), MPTCLaw(300.0, 20.0))
    fast.add(JointTask(talos_leg, j[3:], name="B"), MPTCLaw(40.0, 2.0))
    generic.add(_WrappedJointTask(JointTask(talos_leg, j[:3], name="A")), MPTCLaw(300.0, 20.0))
    generic.add(JointTask(talos_leg, j[3:], name="B"), MPTCLaw(40.0, 2.0))
    shifted = TaskStack(talos_leg)
    shifted.add(_ShiftedJointTask(talos_leg, j[:3], name="A"), MPTCLaw(300.0, 20.0))
    shifted.add(JointTask(talos_leg, j[3:], name="B"), MPTCLaw(40.0, 2.0))
    for q, v in random_states(talos_leg, rng, 2):
        a = Controller(fast).compute(q, v)
        b = Controller(generic).compute(q, v)
        c = Controller(shifted).compute(q, v)
        assert_rel_close(a.tau, b.tau, 1e-12)
        assert_rel_close(c.tasks[0].ev.x_err, a.tasks[0].ev.x_err + 0.1, 1e-12)


def test_mass_matrix_on_demand_is_that_of_its_update(robot, rng):
    (q1, v1), (q2, v2) = random_states(robot, rng, 2)
    t1 = robot.update(q1, v1)
    robot.update(q2, v2)
    d = robot.model.createData()
    assert np.array_equal(t1.M, pin.crba(robot.model, d, q1))
    assert np.array_equal(robot.terms.M, pin.crba(robot.model, d, q2))


def test_requested_frame_placement_is_current(robot, rng):
    fid = robot.frame_id(EE[robot.name])
    d = robot.model.createData()
    for q, v in random_states(robot, rng, 2):
        robot.update(q, v)
        pin.framesForwardKinematics(robot.model, d, q)
        assert np.allclose(
            robot.frame(fid).placement.homogeneous, d.oMf[fid].homogeneous, atol=1e-12
        )
        assert np.allclose(robot.data.oMf[fid].homogeneous, d.oMf[fid].homogeneous, atol=1e-12)


@pytest.mark.parametrize("bad", [np.inf, -np.inf, np.nan])
@pytest.mark.parametrize("which", ["q", "v"])
def test_state_check_rejects_non_finite_without_warnings(panda, bad, which):
    q, v = panda.q_reference.copy(), np.zeros(panda.nv)
    (q if which == "q" else v)[2] = bad
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(StateError, match="NaN/inf entries at indices \\[2\\]"):
            panda.update(q, v)


def test_state_check_accepts_huge_finite_entries(panda):
    v = np.zeros(panda.nv)
    v[0] = v[1] = 1e308  # the fast sum overflows; the exact check decides
    panda.check_state(panda.q_reference, v)
