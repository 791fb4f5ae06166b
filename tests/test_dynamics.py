"""Joint-space and task-space dynamics terms against finite differences and Pinocchio.

Everything passivity rests on is checked here at several random states of both robots:
the Christoffel-consistent C (Mdot - 2C skew), the Jacobian time variation, and the
task-space terms of eqs. (5)-(12) (T_k J_k^T = I, Mdot_k = C_k + C_k^T, Q_k v).
Finite differences are central, along q(t) = integrate(q, t v), so Mdot, Jdot ... are
the total time derivatives at (q, v). Tolerances: see conftest.py.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from conftest import (
    FD_RTOL,
    ID_RTOL,
    assert_rel_close,
    central_difference,
    random_states,
)
from mptc import CartesianTask, JointTask, MPTCLaw, TaskStack
from mptc.references import OrientationReference
from reference_formulas import task_space

N_STATES = 4

FRAMES = {
    "talos_left_leg": ["left_sole_link", "leg_left_4_link"],
    "panda": ["panda_hand", "panda_link4"],
}
EE = {"talos_left_leg": "left_sole_link", "panda": "panda_hand"}


def _frame(model, fid, q, v):
    model.update(q, v)
    return model.frame(fid)


def _M(model, q):
    return model.update(q, np.zeros(model.nv)).M.copy()


# ----------------------------------------------------------------------------- joint space
def test_mass_matrix_symmetric_and_inverse(robot, rng):
    for q, v in random_states(robot, rng, N_STATES):
        terms = robot.update(q, v)
        assert np.array_equal(terms.M, terms.M.T), (
            "M must be exactly symmetric (full matrix, not a triangle)"
        )
        assert_rel_close(terms.Minv, terms.Minv.T, ID_RTOL, what="Minv symmetric")
        assert_rel_close(
            terms.Minv @ terms.M, np.eye(robot.nv), ID_RTOL, scale=1.0, what="Minv M = I"
        )
        assert np.linalg.eigvalsh(terms.M)[0] > 0


def test_Mdot_minus_2C_is_skew_symmetric(robot, rng):
    """Passivity of the joint dynamics: Mdot = C + C^T, i.e. Mdot - 2C skew (Christoffel C)."""
    for q, v in random_states(robot, rng, N_STATES):
        Mdot = central_difference(lambda qq: _M(robot, qq), robot, q, v)
        C = robot.update(q, v).C
        scale = np.abs(Mdot).max() + np.abs(C).max()
        S = Mdot - 2.0 * C
        assert_rel_close(
            S + S.T, np.zeros_like(S), FD_RTOL, scale=scale, what="(Mdot - 2C) + (Mdot - 2C)^T"
        )
        assert_rel_close(C + C.T, Mdot, FD_RTOL, scale=scale, what="Mdot = C + C^T")
        # a C that only reproduces C v would fail the above; make sure the test is not vacuous
        assert np.abs(S).max() > 1e-3 * scale


def test_coriolis_and_gravity_match_rnea(robot, rng):
    for q, v in random_states(robot, rng, N_STATES):
        terms = robot.update(q, v)
        d = robot.model.createData()
        nle = pin.rnea(robot.model, d, q, v, np.zeros(robot.nv))
        g = pin.rnea(robot.model, d, q, np.zeros(robot.nv), np.zeros(robot.nv))
        assert_rel_close(
            terms.C @ v + terms.tau_g, nle, ID_RTOL, what="C v + tau_g = rnea(q, v, 0)"
        )
        assert_rel_close(terms.tau_g, g, ID_RTOL, what="tau_g = rnea(q, 0, 0)")
        # and the full equation of motion (1) against ABA for a random torque
        tau = rng.standard_normal(robot.nv) * 10
        qdd = robot.forward_dynamics(q, v, tau)
        assert_rel_close(terms.M @ qdd + terms.C @ v + terms.tau_g, tau, ID_RTOL, what="eq. (1)")


@pytest.mark.parametrize("which", [0, 1])
def test_frame_jacobian_time_variation_fd(robot, rng, which):
    fid = robot.frame_id(FRAMES[robot.name][which])
    for q, v in random_states(robot, rng, N_STATES):
        Jdot_fd = central_difference(
            lambda qq, v=v: _frame(robot, fid, qq, v).J.copy(), robot, q, v
        )
        robot.update(q, v)
        ft = robot.frame(fid)
        assert_rel_close(ft.Jdot, Jdot_fd, FD_RTOL, what="Jdot vs d/dt J (LOCAL_WORLD_ALIGNED)")
        # J itself: d/dt of the frame position is the linear rows times v
        p_dot = central_difference(
            lambda qq, v=v: _frame(robot, fid, qq, v).placement.translation.copy(), robot, q, v
        )
        robot.update(q, v)
        assert_rel_close(robot.frame(fid).J[:3] @ v, p_dot, FD_RTOL, what="J_lin v = d/dt p")


@pytest.mark.parametrize("which", [0, 1])
def test_Jdot_v_is_classical_acceleration(robot, rng, which):
    fid = robot.frame_id(FRAMES[robot.name][which])
    for q, v in random_states(robot, rng, N_STATES):
        robot.update(q, v)
        d = robot.model.createData()
        pin.forwardKinematics(robot.model, d, q, v, np.zeros(robot.nv))
        pin.updateFramePlacements(robot.model, d)
        a = pin.getFrameClassicalAcceleration(robot.model, d, fid, pin.LOCAL_WORLD_ALIGNED).vector
        assert_rel_close(
            robot.frame(fid).Jdot @ v, a, ID_RTOL, what="Jdot v = classical acceleration"
        )


# ----------------------------------------------------------------------------- task space
def _task_factories(model):
    """(label, factory) of the tasks whose task-space terms are checked."""
    names = model.joint_names
    ee = EE[model.name]
    return [
        ("joint_subset", lambda: JointTask(model, [names[0], names[2], names[-1]], name="sub")),
        ("cart_6d", lambda: CartesianTask(model, ee)),
        ("cart_pos", lambda: CartesianTask(model, ee, axes=["x", "y", "z"], name="pos")),
        ("cart_z", lambda: CartesianTask(model, ee, axes=["z"], name="z")),
        ("cart_ry", lambda: CartesianTask(model, ee, axes=["ry"], name="ry")),
        ("cart_x_rz", lambda: CartesianTask(model, ee, axes=["rz", "x"], name="xrz")),
    ]


TASK_LABELS = ["joint_subset", "cart_6d", "cart_pos", "cart_z", "cart_ry", "cart_x_rz"]


def _task_at(model, task, q, v, t=0.0):
    terms = model.update(q, v)
    ev = task.evaluate(model, t)
    ts = task_space(terms, ev.J, ev.Jdot, model.v, terms.C @ model.v)
    return terms, ev, ts


def _well_conditioned_states(model, task, rng, n, max_cond=1e5):
    """Random states at which the task is far from singular (FD of M_k stays accurate)."""
    out = []
    for q, v in random_states(model, rng, 20 * n):
        _, _, ts = _task_at(model, task, q, v)
        if np.linalg.cond(ts.Li) < max_cond and not ts.damped:
            out.append((q, v))
            if len(out) == n:
                return out
    raise AssertionError(f"fewer than {n} well-conditioned states in {20 * n} draws")


@pytest.mark.parametrize("label", TASK_LABELS)
def test_task_jacobian_matches_evaluate(robot, rng, label):
    """task.evaluate returns the J, Jdot rows of the frame (or the selection) and xd_err = -J v."""
    task = dict(_task_factories(robot))[label]()
    for q, v in random_states(robot, rng, 2):
        _, ev, _ = _task_at(robot, task, q, v)
        assert ev.J.shape == (task.dim, robot.nv) and ev.Jdot.shape == (task.dim, robot.nv)
        assert_rel_close(
            ev.xd_err, -ev.J @ v, ID_RTOL, what="xd_err = -J v for a constant reference"
        )
        if label == "joint_subset":
            J_fd = np.array(
                [
                    central_difference(lambda qq: qq[task.q_idx], robot, q, e)
                    for e in np.eye(robot.nv)
                ]
            ).T
            assert_rel_close(ev.J, J_fd, FD_RTOL, what="joint selection J")
            assert not ev.Jdot.any()
        else:
            rows = task.row_index
            ft = robot.frame(task.frame_id)
            assert_rel_close(ev.J, ft.J[rows], 0.0, scale=1.0, what="rows of the frame J")
            assert_rel_close(ev.Jdot, ft.Jdot[rows], 0.0, scale=1.0, what="rows of the frame Jdot")


@pytest.mark.parametrize("label", TASK_LABELS)
def test_T_times_J_transpose_is_identity(robot, rng, label):
    task = dict(_task_factories(robot))[label]()
    for q, v in _well_conditioned_states(robot, task, rng, N_STATES):
        _, ev, ts = _task_at(robot, task, q, v)
        assert_rel_close(
            ts.T @ ev.J.T, np.eye(task.dim), ID_RTOL, scale=1.0, what="T_k J_k^T = I (eq. 12)"
        )
        assert_rel_close(
            ts.Mk @ ts.Li, np.eye(task.dim), ID_RTOL, scale=1.0, what="M_k (J M^-1 J^T) = I (eq. 9)"
        )
        assert_rel_close(ts.Mk, ts.Mk.T, ID_RTOL, what="M_k symmetric")


@pytest.mark.parametrize("label", TASK_LABELS)
def test_task_inertia_derivative_is_Ck_plus_CkT(robot, rng, label):
    """Eq. (10): d/dt M_k(q(t)) = C_k + C_k^T with C_k = M_k Q_k T_k^T (eq. 11) from task_space."""
    task = dict(_task_factories(robot))[label]()
    for q, v in _well_conditioned_states(robot, task, rng, N_STATES):
        Mk_dot = central_difference(
            lambda qq, v=v: _task_at(robot, task, qq, v)[2].Mk.copy(), robot, q, v
        )
        _, _, ts = _task_at(robot, task, q, v)
        scale = np.abs(Mk_dot).max() + np.abs(ts.Ck).max()
        assert_rel_close(ts.Ck + ts.Ck.T, Mk_dot, FD_RTOL, scale=scale, what="Mdot_k = C_k + C_k^T")
        # C_k is linear in v (it is built from C(q, v) and Jdot(q, v))
        _, _, ts2 = _task_at(robot, task, q, -2.0 * v)
        assert_rel_close(ts2.Ck, -2.0 * ts.Ck, ID_RTOL, what="C_k(q, -2v) = -2 C_k(q, v)")


@pytest.mark.parametrize("label", TASK_LABELS)
def test_task_acceleration_eq5_and_Qv(robot, rng, label):
    """Eq. (5): xdd = J qdd + Jdot v = J M^-1 (tau - tau_g) - Q v, for the ABA qdd of any tau."""
    task = dict(_task_factories(robot))[label]()
    for q, v in random_states(robot, rng, N_STATES):
        terms, ev, ts = _task_at(robot, task, q, v)
        # Q v of eq. (6) from Pinocchio's bias terms
        nle = pin.rnea(robot.model, robot.model.createData(), q, v, np.zeros(robot.nv))
        assert_rel_close(ts.Qv, ts.JMinv @ (nle - terms.tau_g) - ev.Jdot @ v, ID_RTOL, what="Q_k v")
        tau = 20.0 * rng.standard_normal(robot.nv)
        qdd = robot.forward_dynamics(q, v, tau)
        xdd = ev.J @ qdd + ev.Jdot @ v
        assert_rel_close(ts.JMinv @ (tau - terms.tau_g) - ts.Qv, xdd, ID_RTOL, what="eq. (5)")


# ----------------------------------------------------------------------------- orientation error
def test_orientation_error_rate_constant_reference(robot, rng):
    """e = log3(R_ref R^T) (world axes): d/dt e = -Jlog3(R_ref R^T) omega, hence
    e^T de/dt = -e^T omega (isotropic stiffness sees exactly the rate -omega)."""
    ee = EE[robot.name]
    for q, v in random_states(robot, rng, N_STATES):
        R_ref = pin.exp3(0.8 * rng.standard_normal(3))  # an error well away from 0 and from pi
        task = CartesianTask(robot, ee, axes=["rx", "ry", "rz"], name="rot")
        task.set_reference(OrientationReference(R_ref))

        def e_at(qq, v=v, task=task):
            robot.update(qq, v)
            return task.evaluate(robot, 0.0).x_err.copy()

        e_dot = central_difference(e_at, robot, q, v)
        robot.update(q, v)
        ev = task.evaluate(robot, 0.0)
        e, omega = ev.x_err, ev.J @ v
        R_err = R_ref @ robot.frame(task.frame_id).placement.rotation.T
        assert_rel_close(e, pin.log3(R_err), ID_RTOL, what="x_err = log3(R_ref R^T)")
        assert_rel_close(e_dot, -pin.Jlog3(R_err) @ omega, FD_RTOL, what="de/dt = -Jlog3 omega")
        lhs, rhs = e @ e_dot, -e @ omega
        assert abs(lhs - rhs) <= FD_RTOL * np.linalg.norm(e) * np.linalg.norm(omega)
        # xd_err of the task is -omega; for isotropic K the potential rate is e^T K xd_err
        assert_rel_close(ev.xd_err, -omega, ID_RTOL, what="xd_err = -omega")
        # not vacuous: the full derivative is not simply -omega
        assert np.abs(e_dot + omega).max() > 1e-3 * np.abs(omega).max()


# ----------------------------------------------------------------------------- stacked evaluation
def _multi_task_stack(model):
    stack = TaskStack(model)
    for _label, make in _task_factories(model):
        stack.add(make(), MPTCLaw(50.0, 5.0))
    assert len(stack.entries) == len(TASK_LABELS)
    return stack


def _singular_state(model):
    q = np.zeros(model.nq)  # knee straight (leg) / arm stretched up (Panda): 6-D task singular
    return q, np.full(model.nv, 0.3)


def test_stacked_task_space_equals_per_task(robot, rng):
    """The controller's stacked evaluation (TaskStack.evaluate) gives, task by task, the same
    J, Jdot, errors, M_k, T_k, C_k, Q_k v and damping as taskspace.task_space on that task
    alone -- also at a singular state, where some blocks are damped."""
    stack = _multi_task_stack(robot)
    states = random_states(robot, rng, 3) + [_singular_state(robot)]
    for i, (q, v) in enumerate(states):
        terms = robot.update(q, v)
        for tt in stack.evaluate(0.0):
            ev_own = tt.entry.task.evaluate(robot, 0.0)
            ts_own = task_space(terms, ev_own.J, ev_own.Jdot, v, terms.C @ v)
            name = tt.entry.task.name
            for f in ("x_err", "xd_err", "J", "Jdot"):
                assert_rel_close(getattr(tt.ev, f), getattr(ev_own, f), ID_RTOL, what=f"{name}.{f}")
            assert tt.ts.damped == ts_own.damped, name
            for f in ("JMinv", "Li", "Mk", "T", "Qv", "Ck"):
                assert_rel_close(getattr(tt.ts, f), getattr(ts_own, f), ID_RTOL, what=f"{name}.{f}")
        if i == len(states) - 1:
            assert any(tt.ts.damped for tt in stack.evaluate(0.0)), "singular state not singular"


def test_stacked_task_inertia_derivative(robot, rng):
    """Eq. (10) on the blocks the controller uses: d/dt M_k = C_k + C_k^T per task."""
    stack = _multi_task_stack(robot)

    def blocks(q, v):
        robot.update(q, v)
        return stack.evaluate(0.0)

    tested = 0
    for q, v in random_states(robot, rng, 4):
        tts = blocks(q, v)
        if any(tt.ts.damped or np.linalg.cond(tt.ts.Li) > 1e5 for tt in tts):
            continue  # FD of M_k is inaccurate near singularities (covered elsewhere)
        tested += 1
        for k, tt in enumerate(tts):
            Mk_dot = central_difference(
                lambda qq, v=v, k=k: blocks(qq, v)[k].ts.Mk.copy(), robot, q, v
            )
            tt = blocks(q, v)[k]
            scale = np.abs(Mk_dot).max() + np.abs(tt.ts.Ck).max()
            assert_rel_close(
                tt.ts.Ck + tt.ts.Ck.T,
                Mk_dot,
                FD_RTOL,
                scale=scale,
                what=f"{tt.entry.task.name}: Mdot_k = C_k + C_k^T",
            )
    assert tested >= 2, "too few well-conditioned states"
