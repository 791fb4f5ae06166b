"""Regularisation of uncovered DoF (T^T W T singular) and damping at task singularities.

DESIGN.md: if the tasks do not cover all DoF, T^T W T is singular -- a documented
regularisation must give finite torques and must not disturb the identities when the tasks
do cover all DoF; near task singularities J_k M^-1 J_k^T loses rank and a damped inverse
must keep torques finite (never NaN / inf).
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import ID_RTOL, assert_rel_close, random_states
from mptc import CartesianTask, IDLaw, JointTask, MPTCLaw, PostureTask, TaskStack
from mptc import Controller as _Controller
from mptc.linalg import block_diag
from mptc.solvers import PinvSolver


def Controller(stack, solver=None):  # noqa: N802 - stands in for mptc.Controller
    """mptc.Controller solving eq. (36) alone: these tests check its formulas at random
    states whose torques are often beyond the effort limits (the default solver then solves
    the limited QP instead, tested in test_qp.py and test_limits.py)."""
    return _Controller(stack, solver or PinvSolver(stack.model, torque_limits=False))


K6 = [2000.0] * 3 + [100.0] * 3
D6 = [500.0] * 3 + [20.0] * 3


def _position_only(model):
    stack = TaskStack(model)
    stack.add(
        CartesianTask(model, "panda_hand", axes=["x", "y", "z"], name="pos"), MPTCLaw(500.0, 50.0)
    )
    return stack


def test_uncovered_dof_regularised_towards_gravity(panda, rng):
    """3-D position task on the 7-DoF Panda: 4 DoF uncovered. The solve is regularised
    (rho > 0) towards the gravity torque (the documented prior), so tau -> the solution of
    T tau = f_des closest to tau_g: tau_g + T^+ (f_des - T tau_g), up to O(rho) terms."""
    ctrl = Controller(_position_only(panda))
    for q, v in random_states(panda, rng, 4):
        res = ctrl.compute(q, v)
        assert np.isfinite(res.tau).all()
        assert res.regularization > 0
        T, f, _ = res.stacked()
        # rho ~ 1e-9 lambda_max(H): the task rows are met to ~1e-9 * cond relative
        assert_rel_close(T @ res.tau, f, 1e-6, what="task rows still achieved")
        g = panda.terms.tau_g
        tau_min_dev = g + np.linalg.pinv(T) @ (f - T @ g)
        assert_rel_close(res.tau, tau_min_dev, 1e-5, what="uncovered directions pulled to tau_g")


def test_full_cover_has_no_regularisation(panda, rng):
    """Position task + low-weight posture (covers all DoF): rho == 0 exactly, and the PWOW
    identities (J^T Psi E_T = 0, closed form) hold at round-off as without any regulariser."""
    stack = _position_only(panda)
    stack.add(PostureTask(panda), MPTCLaw(10.0, 1.0), weight=1e-3)
    ctrl = Controller(stack)
    for q, v in random_states(panda, rng, 4):
        res = ctrl.compute(q, v)
        assert res.regularization == 0.0
        J = np.vstack([t.ev.J for t in res.tasks])
        Psi = np.diag(np.concatenate([np.full(t.ev.J.shape[0], t.entry.weight) for t in res.tasks]))
        Lam = block_diag([t.ts.Mk for t in res.tasks])
        f = np.concatenate([t.f_des for t in res.tasks])
        E = res.tradeoff_matrix()
        assert np.linalg.norm(J.T @ Psi @ E, 2) < ID_RTOL * np.linalg.norm(
            J.T @ Psi, 2
        ) * np.linalg.norm(E, 2)
        tau = panda.terms.M @ np.linalg.solve(J.T @ Psi @ Lam @ J, J.T @ Psi @ f)
        assert_rel_close(res.tau, tau, ID_RTOL, what="PWOW closed form")


def test_square_joint_stack_has_no_regularisation(robot, rng):
    n = robot.joint_names
    stack = TaskStack(robot)
    stack.add(JointTask(robot, n[:3], name="A"), MPTCLaw(300.0, [40.0, 20.0, 10.0]))
    stack.add(JointTask(robot, n[3:], name="B"), MPTCLaw(40.0, 2.0))
    ctrl = Controller(stack)
    for q, v in random_states(robot, rng, 3):
        res = ctrl.compute(q, v)
        T, f, _ = res.stacked()
        assert res.regularization == 0.0
        assert not any(t.ts.damped for t in res.tasks)
        assert_rel_close(T @ res.tau, f, ID_RTOL, what="T tau = f_des")


# ----------------------------------------------------------------------------- singularities
def _cart6(model, frame, posture_weight=None):
    stack = TaskStack(model)
    stack.add(CartesianTask(model, frame, name="ee"), MPTCLaw(K6, D6))
    if posture_weight is not None:
        stack.add(PostureTask(model), MPTCLaw(10.0, 1.0), weight=posture_weight)
    return stack


SINGULAR = {
    # knee straight: hip pitch, knee and ankle pitch axes parallel; the sole cannot move
    # along the leg
    "talos_left_leg": ("left_sole_link", np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0]), 3),
    # fully stretched upwards (joint 4 at 0, outside its URDF limit but kinematically valid)
    "panda": ("panda_hand", np.zeros(7), 3),
    # elbow straight, arm pointing up
    "ur5": ("tool0", np.array([0.0, -np.pi / 2, 0.0, -np.pi / 2, 0.3, 0.0]), 2),
}


@pytest.mark.parametrize("name", list(SINGULAR))
@pytest.mark.parametrize("posture", [None, 0.01])
def test_singular_configuration_finite_and_damped(load_robot, rng, name, posture):
    model = load_robot(name)
    frame, q_sing, joint = SINGULAR[name]
    ctrl = Controller(_cart6(model, frame, posture))
    for v in (np.zeros(model.nv), rng.standard_normal(model.nv)):
        res = ctrl.compute(q_sing, v)
        ee = res.task("ee")
        assert ee.ts.damped, "J M^-1 J^T is singular here: the damped inverse must be used"
        assert (
            np.isfinite(res.tau).all()
            and np.isfinite(ee.ts.Mk).all()
            and np.isfinite(ee.f_des).all()
        )
        assert np.isfinite(res.lyapunov.V) and np.isfinite(res.lyapunov.Vdot_cmd)
        if posture is None and name != "panda":
            # square robot, rank-deficient T: the stack solve needs regularisation as well
            assert res.regularization > 0
        # well away from the singularity nothing is damped
        q_ok = q_sing.copy()
        q_ok[joint] += -0.5 if name == "panda" else 0.5
        res_ok = ctrl.compute(q_ok, v)
        assert not res_ok.task("ee").ts.damped


@pytest.mark.parametrize("name", list(SINGULAR))
def test_torque_bounded_and_continuous_towards_singularity(load_robot, name):
    """Approaching the singularity the torque stays bounded (no 1/distance blow-up) and varies
    continuously through the switches of the damping and of the stack regularisation: refining
    the sweep 10x shrinks the largest step between neighbours at least 5x."""
    model = load_robot(name)
    frame, q_sing, joint = SINGULAR[name]
    ctrl = Controller(_cart6(model, frame))
    v = np.full(model.nv, 0.1)
    sign = -1.0 if name == "panda" else 1.0

    def tau_at(d):
        q = q_sing.copy()
        q[joint] += sign * d
        return ctrl.compute(q, v).tau

    tau_far = tau_at(0.5)
    ds = np.geomspace(1e-1, 1e-8, 160)
    taus = np.array([tau_at(d) for d in ds] + [tau_at(0.0)])
    assert np.isfinite(taus).all()
    assert np.abs(taus).max() < 20.0 * np.abs(tau_far).max()
    # locate the steepest step and refine around it
    steps = np.abs(np.diff(taus[:-1], axis=0)).max(axis=1)
    i = int(np.argmax(steps))
    lo, hi = ds[i + 1], ds[i]
    coarse = np.array([tau_at(d) for d in np.linspace(lo, hi, 11)])
    fine = np.array([tau_at(d) for d in np.linspace(lo, hi, 101)])
    jump_coarse = np.abs(np.diff(coarse, axis=0)).max()
    jump_fine = np.abs(np.diff(fine, axis=0)).max()
    assert jump_fine < jump_coarse / 5.0 + 1e-9 * np.abs(tau_far).max(), (jump_coarse, jump_fine)


TRADEOFF_BUG = (
    "ControlResult.tradeoff_matrix() -> solvers.pinv.tradeoff_matrix solves with the singular "
    "H = T^T W T when the tasks do not cover all DoF and, depending on the state, raises numpy "
    "LinAlgError 'Singular matrix' (untyped) or returns round-off luck, although compute() "
    "succeeded with regularization > 0. Fix: build E_T with the same "
    "regularised inverse the solve used (I - T (H + rho I)^-1 T^T W), e.g. store rho/H in "
    "ControlResult, or use a pseudo-inverse."
)


def test_tradeoff_matrix_of_uncovered_stack(panda, rng):
    """3 achievable rows on 7 DoF: E_T = I - T (T^T W T)^+ T^T W = 0 (T has full row rank)."""
    ctrl = Controller(_position_only(panda))
    for q, v in random_states(panda, rng, 12):  # LU on the singular H fails at some of them
        res = ctrl.compute(q, v)
        E = res.tradeoff_matrix()
        assert np.isfinite(E).all()
        assert np.abs(E).max() < 1e-5


ID_SINGULAR_BUG = (
    "laws.IDLaw.match_gains(ts.Mk) inverts the *damped* task inertia with np.linalg.inv: at a "
    "singular first state M_k is rank deficient, kp, kd come out ~1e46 and the torque ~1e15 Nm "
    "(finite, so no SolverError). Fix: match with the undamped inverse that is already "
    "available, kp = ts.Li @ K, kd = ts.Li @ D (Li = J M^-1 J^T = M_k^-1), i.e. call "
    "match_gains on ts.Li instead of inverting ts.Mk."
)


@pytest.mark.parametrize("knee", [0.0, 1e-6])
def test_id_law_matched_at_singular_state_is_bounded(load_robot, knee):
    """ID gains matched at a (near-)singular state: bounded gains and torques; at rest the
    matched ID torque equals the MPTC torque (see test_stack), here ~8 Nm."""
    model = load_robot("talos_left_leg")
    q, v = np.array([0.0, 0.0, 0.0, knee, 0.0, 0.0]), np.zeros(6)
    s_id = TaskStack(model)
    s_id.add(CartesianTask(model, "left_sole_link", name="ee"), IDLaw(K6, D6))
    res_id = Controller(s_id).compute(q, v)
    res_mptc = Controller(_cart6(model, "left_sole_link")).compute(q, v)
    law = s_id.entries[0].law
    Li = res_id.tasks[0].ts.Li
    assert np.abs(law.kp).max() < 10.0 * np.abs(Li @ np.diag(K6)).max()
    assert np.abs(res_id.tau).max() < 10.0 * np.abs(res_mptc.tau).max()
