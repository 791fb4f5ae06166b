"""Stack-level mathematics of Sec. III: trade-off matrix, PWOW, Lyapunov rates, granularity.

Stacks (regulation unless stated):

* conflicting: joint task A (first 3 joints, K=300, D=diag(40,20,10)), joint task B (the
  remaining joints, K=40, D=2) and a 6-D CartesianTask on the end effector (K=diag(2000 x3,
  100 x3), D=diag(500 x3, 20 x3)) whose reference is offset from the pose the joint
  references imply -- 12 rows on the 6-DoF Talos leg, 13 rows on the 7-DoF Panda.
* square: A + B only (T square and invertible, E_T = 0).

Tolerances (see conftest.py): identities ID_RTOL relative to the natural scale of each
expression; "clearly non-zero" means at least 1e-3 of that scale, five orders above the
round-off level, so the test tells the weightings apart.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import reference_formulas as rf
from conftest import ID_RTOL, assert_rel_close, random_states
from mptc import (
    CartesianTask,
    IDLaw,
    JointTask,
    MPTCLaw,
    TaskStack,
    fully_coupled,
    fully_decoupled,
)
from mptc import Controller as _Controller
from mptc.linalg import block_diag
from mptc.references import Constant, OrientationReference, Sinusoid
from mptc.solvers import PinvSolver


def Controller(stack, solver=None):  # noqa: N802 - stands in for mptc.Controller
    """mptc.Controller solving eq. (36) alone: these tests check its formulas at random
    states whose torques are often beyond the effort limits (the default solver then solves
    the limited QP instead, tested in test_qp.py and test_limits.py)."""
    return _Controller(stack, solver or PinvSolver(stack.model, torque_limits=False))


EE = {"talos_left_leg": "left_sole_link", "panda": "panda_hand"}
K_A, D_A = 300.0, [40.0, 20.0, 10.0]
K_B, D_B = 40.0, 2.0
K_CART = np.diag([2000.0] * 3 + [100.0] * 3)
D_CART = np.diag([500.0] * 3 + [20.0] * 3)
PSIS = [(1.0, 1.0, 1.0), (2.0, 0.3, 5.0)]
N_STATES = 3
NONZERO = 1e-3


# ----------------------------------------------------------------------------- builders
def _ee_pose(model):
    d = model.model.createData()
    pin.framesForwardKinematics(model.model, d, model.q_reference)
    return d.oMf[model.frame_id(EE[model.name])].copy()


def _cart_task(model, tracking=False):
    pose = _ee_pose(model)
    p0 = pose.translation + np.array([0.05, -0.03, 0.04])  # inconsistent with the joint refs
    R0 = pin.exp3(np.array([0.1, -0.1, 0.05])) @ pose.rotation
    if tracking:
        pos = Sinusoid(p0, [0.05, 0.03, 0.04], [0.7, 0.5, 0.9], [0.0, 1.0, 2.0])
        rot = OrientationReference(R0, axis=[0.3, -0.2, 1.0], angle=Sinusoid([0.0], [0.3], [0.6]))
    else:
        pos, rot = Constant(p0), OrientationReference(R0)
    return CartesianTask(model, EE[model.name], position=pos, orientation=rot, name="cart")


def _joint_tasks(model, tracking=False):
    n = model.joint_names
    tasks = []
    for name, joints, phase in (("A", n[:3], 0.0), ("B", n[3:], 1.3)):
        q_idx = model.joint_indices(joints)[0]
        ref = None
        if tracking:
            ref = Sinusoid(model.q_reference[q_idx], 0.2, 0.5 + 0.1 * np.arange(len(joints)), phase)
        tasks.append(JointTask(model, joints, reference=ref, name=name))
    return tasks


def build_stack(
    model,
    weighting="pwow",
    psi=(1.0, 1.0, 1.0),
    cart=True,
    tracking=False,
    law="mptc",
    id_gains=None,
):
    stack = TaskStack(model, weighting=weighting)
    A, B = _joint_tasks(model, tracking)
    if law == "mptc":
        laws = [MPTCLaw(K_A, D_A), MPTCLaw(K_B, D_B)]
    else:
        kp, kd = id_gains if id_gains is not None else (None, None)
        laws = [IDLaw(K_A, D_A, kp, kd), IDLaw(K_B, D_B, kp, kd)]
    stack.add(A, laws[0], weight=psi[0])
    stack.add(B, laws[1], weight=psi[1])
    if cart:
        stack.add(_cart_task(model, tracking), MPTCLaw(K_CART, D_CART), weight=psi[2])
    return stack


def _stacked(res):
    """J, Psi (per row), Lambda, xd_err, xd_ref, f_des, T of a ControlResult."""
    tt = res.tasks
    J = np.vstack([t.ev.J for t in tt])
    Psi = np.diag(np.concatenate([np.full(t.ev.J.shape[0], t.entry.weight) for t in tt]))
    Lam = block_diag([t.ts.Mk for t in tt])
    xd = np.concatenate([t.ev.xd_err for t in tt])
    xd_ref = np.concatenate([t.ev.xd_ref for t in tt])
    f = np.concatenate([t.f_des for t in tt])
    T = np.vstack([t.ts.T for t in tt])
    return J, Psi, Lam, xd, xd_ref, f, T


def _ratio(A, B, C):
    """|A| / (|B| |C|) in the spectral norm: the round-off level of a product A = B C that
    should vanish."""
    return np.linalg.norm(A, 2) / (np.linalg.norm(B, 2) * np.linalg.norm(C, 2))


# ----------------------------------------------------------------------------- PWOW (eqs. 37-43)
@pytest.mark.parametrize("psi", PSIS)
def test_pwow_JT_Psi_ET_vanishes(robot, rng, psi):
    """Eq. (42): J^T Psi E_T = 0 for W = Lambda^-1 Psi; clearly non-zero for W = Psi (identity)."""
    ctrl_p = Controller(build_stack(robot, "pwow", psi))
    ctrl_i = Controller(build_stack(robot, "identity", psi))
    for q, v in random_states(robot, rng, N_STATES):
        res = ctrl_p.compute(q, v)
        J, Psi, _, _, _, f, _ = _stacked(res)
        E = res.tradeoff_matrix()
        assert np.linalg.norm(E @ f) > NONZERO * np.linalg.norm(f), "stack should be conflicting"
        assert _ratio(J.T @ Psi @ E, J.T @ Psi, E) < ID_RTOL
        # E_T is a projector (idempotent) whatever W
        assert_rel_close(E @ E, E, ID_RTOL, what="E_T^2 = E_T")

        res_i = ctrl_i.compute(q, v)
        J, Psi, _, _, _, _, _ = _stacked(res_i)
        E = res_i.tradeoff_matrix()
        assert _ratio(J.T @ Psi @ E, J.T @ Psi, E) > NONZERO


@pytest.mark.parametrize("psi", PSIS)
@pytest.mark.parametrize("weighting", ["pwow", "identity", "acceleration"])
def test_tau_minimises_cost(robot, rng, psi, weighting):
    """Eq. (35)-(36): the gradient T^T W (f_des - T tau) of G vanishes at tau_cmd."""
    ctrl = Controller(build_stack(robot, weighting, psi))
    for q, v in random_states(robot, rng, N_STATES):
        res = ctrl.compute(q, v)
        T, f, W = res.stacked()
        assert res.regularization == 0.0
        grad = T.T @ W @ (f - T @ res.tau)
        scale = np.linalg.norm(T.T @ W, 2) * np.linalg.norm(f)
        assert np.linalg.norm(grad) < ID_RTOL * scale
        if weighting == "pwow":
            Lam = block_diag([t.ts.Mk for t in res.tasks])
            Psi = np.diag(
                np.concatenate([np.full(t.ev.J.shape[0], t.entry.weight) for t in res.tasks])
            )
            assert_rel_close(
                W, np.linalg.inv(Lam) @ Psi, ID_RTOL, what="W = Lambda^-1 Psi (eq. 41)"
            )


@pytest.mark.parametrize("psi", PSIS)
def test_pwow_closed_form(robot, rng, psi):
    """tau = M (J^T Psi Lambda J)^-1 J^T Psi f_des (DESIGN.md) equals the Controller torque."""
    ctrl = Controller(build_stack(robot, "pwow", psi))
    for q, v in random_states(robot, rng, N_STATES):
        res = ctrl.compute(q, v)
        J, Psi, Lam, _, _, f, _ = _stacked(res)
        M = robot.terms.M
        tau = M @ np.linalg.solve(J.T @ Psi @ Lam @ J, J.T @ Psi @ f)
        assert_rel_close(res.tau, tau, ID_RTOL, what="closed-form PWOW torque")


@pytest.mark.parametrize("psi", PSIS)
def test_commanded_lyapunov_rate_regulation(robot, rng, psi):
    """Eq. (43): Vdot_cmd_err = 0 under PWOW in the conflicting regulation case (only the sum:
    the per-task terms are not zero); clearly non-zero under the identity weighting (eq. 40)."""
    ctrl_p = Controller(build_stack(robot, "pwow", psi))
    ctrl_i = Controller(build_stack(robot, "identity", psi))
    for q, v in random_states(robot, rng, N_STATES):
        for ctrl, pwow in ((ctrl_p, True), (ctrl_i, False)):
            res = ctrl.compute(q, v)
            J, Psi, _, xd, _, f, T = _stacked(res)
            lyap = res.lyapunov
            # eq. (29) recomputed independently
            f_err = f - T @ res.tau
            assert lyap.Vdot_cmd_err == pytest.approx(xd @ Psi @ f_err, rel=ID_RTOL, abs=1e-12)
            scale = np.abs(Psi @ xd) @ np.abs(f_err)  # sum of |psi_k xd_i f~_i|
            assert scale > 0
            assert lyap.Vdot_cmd == pytest.approx(
                lyap.Vdot_des + lyap.Vdot_cmd_err, rel=1e-12, abs=1e-12
            )
            if pwow:
                assert abs(lyap.Vdot_cmd_err) < ID_RTOL * scale
                assert np.abs(lyap.psi * lyap.Vdot_k_cmd_err).max() > NONZERO * scale
            else:
                assert abs(lyap.Vdot_cmd_err) > NONZERO * scale
            # eq. (13), (26) and the dissipative part of eq. (27)
            for tt, Vk in zip(res.tasks, lyap.V_k, strict=True):
                ev, law = tt.ev, tt.entry.law
                assert Vk == pytest.approx(
                    0.5 * ev.xd_err @ tt.ts.Mk @ ev.xd_err + 0.5 * ev.x_err @ law.K @ ev.x_err,
                    rel=1e-12,
                )
            assert lyap.V == pytest.approx(lyap.psi @ lyap.V_k, rel=1e-12)
            assert lyap.Vdot_des <= 0


def test_tracking_commanded_rate_eq46(robot, rng):
    """Tracking, conflicting, PWOW: Vdot_cmd_err = xdot_ref^T Psi E_T f_des (eq. 46), generally
    non-zero; under any W the general form (eq. 39) (xdot_ref - J v)^T Psi E_T f_des holds."""
    for weighting in ("pwow", "identity"):
        ctrl = Controller(build_stack(robot, weighting, PSIS[1], tracking=True))
        for i, (q, v) in enumerate(random_states(robot, rng, N_STATES)):
            t = 0.37 + 0.61 * i
            res = ctrl.compute(q, v, t)
            J, Psi, _, xd, xd_ref, f, _ = _stacked(res)
            E = res.tradeoff_matrix()
            Vc = res.lyapunov.Vdot_cmd_err
            scale = np.linalg.norm(Psi @ xd) * np.linalg.norm(E @ f) + np.linalg.norm(
                Psi @ xd_ref
            ) * np.linalg.norm(E @ f)
            assert abs(Vc - xd @ Psi @ E @ f) < ID_RTOL * scale, "eq. (39)"
            if weighting == "pwow":
                assert abs(Vc - xd_ref @ Psi @ E @ f) < ID_RTOL * scale, "eq. (46)"
                assert abs(Vc) > NONZERO * np.linalg.norm(Psi @ xd_ref) * np.linalg.norm(E @ f)


# ----------------------------------------------------------------------------- square stacks
@pytest.mark.parametrize("tracking", [False, True])
def test_square_stack_is_exact(robot, rng, tracking):
    """T square and invertible: E_T = 0, T tau = f_des, Vdot_cmd_err = 0 and W does not matter."""
    ctrl_p = Controller(build_stack(robot, "pwow", PSIS[1], cart=False, tracking=tracking))
    ctrl_i = Controller(build_stack(robot, "identity", PSIS[1], cart=False, tracking=tracking))
    for q, v in random_states(robot, rng, N_STATES):
        res = ctrl_p.compute(q, v, 0.8)
        J, Psi, _, xd, _, f, T = _stacked(res)
        assert T.shape == (robot.nv, robot.nv)
        assert np.abs(res.tradeoff_matrix()).max() < ID_RTOL
        assert_rel_close(T @ res.tau, f, ID_RTOL, what="T tau = f_des")
        assert abs(res.lyapunov.Vdot_cmd_err) < ID_RTOL * np.linalg.norm(Psi @ xd) * np.linalg.norm(
            f
        )
        assert_rel_close(ctrl_i.compute(q, v, 0.8).tau, res.tau, ID_RTOL, what="same tau for any W")


@pytest.mark.parametrize("gains", ["given", "matched"])
def test_id_law_square_commands_accelerations(robot, rng, gains):
    """ID law (eq. 51/52) in a square stack: the forward-dynamics accelerations satisfy
    J_k qdd + Jdot_k v = xdd_ref + kd xd_err + kp x_err exactly."""
    id_gains = (25.0, 10.0) if gains == "given" else None
    stack = build_stack(robot, "pwow", cart=False, tracking=True, law="id", id_gains=id_gains)
    ctrl = Controller(stack)
    for i, (q, v) in enumerate(random_states(robot, rng, N_STATES)):
        res = ctrl.compute(q, v, 0.2 + 0.3 * i)
        qdd = np.linalg.solve(robot.terms.M, res.tau - robot.terms.C @ v - robot.terms.tau_g)
        assert_rel_close(qdd, robot.forward_dynamics(q, v, res.tau), ID_RTOL, what="qdd vs ABA")
        for tt in res.tasks:
            law, ev = tt.entry.law, tt.ev
            if gains == "given":
                assert_rel_close(law.kp, 25.0 * np.eye(ev.J.shape[0]), 0, scale=1, what="kp")
            want = ev.xdd_ref + law.kd @ ev.xd_err + law.kp @ ev.x_err
            assert_rel_close(
                ev.J @ qdd + ev.Jdot @ v, want, ID_RTOL, what=f"{tt.entry.task.name} xdd"
            )
            assert np.abs(ev.xdd_ref).max() > 0 and np.abs(ev.x_err).max() > 0


def test_id_law_matched_gains_and_cartesian(talos_leg, rng):
    """Matched ID gains are kp = M_k0^-1 K, kd = M_k0^-1 D at the first state, then constant;
    a single 6-D Cartesian ID task is square on the 6-DoF leg and exercises Jdot v."""
    model = talos_leg
    stack = TaskStack(model)
    task = _cart_task(model, tracking=True)
    law = IDLaw(K_CART, D_CART)
    stack.add(task, law)
    ctrl = Controller(stack)
    states = random_states(model, rng, 3)
    for i, (q, v) in enumerate(states):
        q = model.q_reference + 0.1 * (q - model.q_reference)  # keep the knee bent (non-singular)
        res = ctrl.compute(q, v, 0.1 + 0.2 * i)
        tt = res.tasks[0]
        if i == 0:
            kp0, kd0 = law.kp.copy(), law.kd.copy()
            Mk_inv = np.linalg.inv(tt.ts.Mk)
            assert_rel_close(kp0, Mk_inv @ K_CART, ID_RTOL, what="kp = Mk^-1 K")
            assert_rel_close(kd0, Mk_inv @ D_CART, ID_RTOL, what="kd = Mk^-1 D")
        else:
            assert np.array_equal(law.kp, kp0) and np.array_equal(law.kd, kd0), (
                "ID gains must stay constant"
            )
        qdd = model.forward_dynamics(q, v, res.tau)
        ev = tt.ev
        want = ev.xdd_ref + law.kd @ ev.xd_err + law.kp @ ev.x_err
        assert_rel_close(ev.J @ qdd + ev.Jdot @ v, want, ID_RTOL, what="Cartesian ID accelerations")
        # not vacuous: dropping Jdot v would break the identity far above its tolerance
        assert np.abs(ev.Jdot @ v).max() > 1e3 * ID_RTOL * np.abs(want).max()


def test_id_matched_equals_mptc_at_rest(robot, rng):
    """At v = 0 (C_k = 0) and the state where the ID gains are matched (kp = M_k^-1 K,
    kd = M_k^-1 D), eq. (52) and eq. (53) coincide: a hybrid conflicting stack (ID joint tasks
    A, B next to the MPTC Cartesian task, Sec. V-B) gives the all-MPTC torque."""
    for q, _ in random_states(robot, rng, N_STATES):
        v0 = np.zeros(robot.nv)
        tau_id = Controller(build_stack(robot, "pwow", PSIS[1], law="id")).compute(q, v0).tau
        tau_mptc = Controller(build_stack(robot, "pwow", PSIS[1])).compute(q, v0).tau
        assert_rel_close(tau_id, tau_mptc, ID_RTOL, what="matched ID = MPTC at rest")
        # with motion, at the matching q, the laws differ by exactly the task Coriolis term:
        # f_ID + C_k xd_err = f_MPTC (eq. 52 vs 53 with D_MPTC = M_k^-1 (C_k + D_k))
        v = rng.standard_normal(robot.nv)
        ctrl_id = Controller(build_stack(robot, "pwow", PSIS[1], law="id"))
        ctrl_id.compute(q, v0)  # gains matched here
        res_id = ctrl_id.compute(q, v)
        res_mptc = Controller(build_stack(robot, "pwow", PSIS[1])).compute(q, v)
        for a, b in zip(res_id.tasks, res_mptc.tasks, strict=True):
            if not isinstance(a.entry.law, IDLaw):  # the Cartesian task is MPTC in both stacks
                assert_rel_close(a.f_des, b.f_des, ID_RTOL, what="same MPTC task")
                continue
            assert_rel_close(
                a.f_des + a.ts.Ck @ a.ev.xd_err, b.f_des, ID_RTOL, what="f_ID + C_k xd = f_MPTC"
            )
            assert_rel_close(
                a.f_passive, b.f_des, ID_RTOL, what="ID task's reference impedance force"
            )
            assert np.abs(a.ts.Ck @ a.ev.xd_err).max() > NONZERO * ID_RTOL * np.abs(b.f_des).max()


# -------------------------------------------------------------------------- granularity (Sec. IV)
def test_fully_coupled_square_is_pd_plus(robot, rng):
    """FC-PTC of the square A+B stack: one task with J = I (A, B are the first and the last
    joints), so M_k = M, T = I, C_k = C and tau = f_des is PD+ (Slotine-Li):
        tau = M qdd_ref + C qd_ref + tau_g + D (qd_ref - v) + K (q_ref - q).
    The MPTC torque of the separate tasks A, B is *not* PD+: T_A D e_d != D_A e_d,A unless
    M is block diagonal, so it differs (derived, asserted below)."""
    stack = build_stack(robot, "pwow", cart=False, tracking=True)
    fc = fully_coupled(stack)
    assert len(fc.entries) == 1 and fc.dim == robot.nv
    K = block_diag([e.law.K for e in stack.entries])
    D = block_diag([e.law.D for e in stack.entries])
    ctrl, ctrl_mptc = Controller(fc), Controller(stack)
    for i, (q, v) in enumerate(random_states(robot, rng, N_STATES)):
        t = 0.25 + 0.4 * i
        res = ctrl.compute(q, v, t)
        tt = res.tasks[0]
        assert_rel_close(tt.ev.J, np.eye(robot.nv), 0, scale=1, what="merged J")
        terms = robot.terms
        refs = [e.task.reference(t) for e in stack.entries]
        q_ref = np.concatenate([r[0] for r in refs])
        qd_ref = np.concatenate([r[1] for r in refs])
        qdd_ref = np.concatenate([r[2] for r in refs])
        tau_pdp = (
            terms.M @ qdd_ref + terms.C @ qd_ref + terms.tau_g + D @ (qd_ref - v) + K @ (q_ref - q)
        )
        assert_rel_close(res.tau, tau_pdp, ID_RTOL, what="FC-PTC = PD+")
        assert_rel_close(res.tau, tt.f_des, ID_RTOL, what="tau = f_des (T = I)")
        tau_mptc = ctrl_mptc.compute(q, v, t).tau
        assert np.abs(tau_mptc - tau_pdp).max() > NONZERO * np.abs(tau_pdp).max()


def test_fully_coupled_overdetermined_is_JT_f(robot, rng):
    """FC-PTC of the conflicting stack (rows > DoF): M_k is the (damped) pseudo-inverse of the
    rank-deficient J M^-1 J^T and the solve gives tau = J^T f_des (fully_coupled docstring):
    with L = J M^-1 J^T, H = M^-1 J^T L^+ J M^-1, rhs = M^-1 J^T L^+ L f = M^-1 J^T f and
    H (J^T f) = M^-1 J^T L^+ L f = rhs."""
    fc = fully_coupled(build_stack(robot, "pwow"))
    ctrl = Controller(fc)
    for q, v in random_states(robot, rng, N_STATES):
        res = ctrl.compute(q, v)
        tt = res.tasks[0]
        assert tt.ev.J.shape[0] > robot.nv
        assert tt.ts.damped, "J M^-1 J^T of a 12/13-row task on 6/7 DoF is singular"
        assert np.isfinite(res.tau).all() and np.isfinite(tt.f_des).all()
        # tolerance: M_k comes from the damped inverse (relative damping 1e-8 of the largest
        # eigenvalue), so 1e-6 relative is the honest level here
        assert_rel_close(res.tau, tt.ev.J.T @ tt.f_des, 1e-6, what="FC-PTC tau = J^T f_des")


def test_fully_decoupled_square(robot, rng):
    """FD-PTC: one task per row. In the square A+B stack T is still square and invertible, so
    T tau = f_des and each joint i follows its own row law (eq. 53 with scalar M_i):
        qdd_i = qdd_ref,i + M_i^-1 (C_i + D_i) e_d,i + M_i^-1 K_i e_i,  M_i = 1 / (M^-1)_ii.
    This is not the MPTC torque of the grouped tasks (whose M_A is a 3x3 block): derived,
    asserted below as a difference."""
    stack = build_stack(robot, "pwow", cart=False, tracking=True)
    fd = fully_decoupled(stack)
    assert [e.task.dim for e in fd.entries] == [1] * robot.nv
    # row tasks are named "<task>.<row label>" so rows of tasks that share joints stay distinct
    expected = [f"{e.task.name}.{lab}" for e in stack.entries for lab in e.task.row_labels()]
    assert [e.task.name for e in fd.entries] == expected
    assert [n.split(".", 1)[1] for n in expected] == robot.joint_names
    ctrl, ctrl_mptc = Controller(fd), Controller(stack)
    for i, (q, v) in enumerate(random_states(robot, rng, N_STATES)):
        t = 0.3 + 0.5 * i
        res = ctrl.compute(q, v, t)
        J, Psi, _, xd, _, f, T = _stacked(res)
        assert np.isfinite(res.tau).all()
        assert_rel_close(T @ res.tau, f, ID_RTOL, what="FD-PTC T tau = f_des")
        qdd = robot.forward_dynamics(q, v, res.tau)
        Minv = robot.terms.Minv
        for j, tt in enumerate(res.tasks):
            Mi = 1.0 / Minv[j, j]
            assert tt.ts.Mk[0, 0] == pytest.approx(Mi, rel=ID_RTOL)
            ev, law = tt.ev, tt.entry.law
            want = (
                ev.xdd_ref[0]
                + ((tt.ts.Ck[0, 0] + law.D[0, 0]) * ev.xd_err[0] + law.K[0, 0] * ev.x_err[0]) / Mi
            )
            assert qdd[j] == pytest.approx(want, rel=1e-7, abs=ID_RTOL * np.abs(qdd).max())
        tau_mptc = ctrl_mptc.compute(q, v, t).tau
        assert np.abs(tau_mptc - res.tau).max() > NONZERO * np.abs(res.tau).max()


def test_fully_decoupled_conflicting_keeps_pwow_identity(robot, rng):
    fd = fully_decoupled(build_stack(robot, "pwow", PSIS[1]))
    assert fd.dim == build_stack(robot, "pwow").dim and all(e.task.dim == 1 for e in fd.entries)
    ctrl = Controller(fd)
    for q, v in random_states(robot, rng, 2):
        res = ctrl.compute(q, v)
        J, Psi, _, xd, _, f, _ = _stacked(res)
        E = res.tradeoff_matrix()
        assert np.isfinite(res.tau).all()
        assert _ratio(J.T @ Psi @ E, J.T @ Psi, E) < ID_RTOL
        assert abs(res.lyapunov.Vdot_cmd_err) < ID_RTOL * np.linalg.norm(Psi @ xd) * np.linalg.norm(
            f
        )


# ----------------------------------------------------------------------------- Lyapunov rates
@pytest.mark.parametrize("tracking", [False, True])
@pytest.mark.parametrize("weighting", ["pwow", "identity"])
def test_actual_rate_decomposition(robot, rng, tracking, weighting):
    """Exact model: actual_rate(qdd(tau_cmd)) = Vdot_cmd (eq. 32 with Vdot_real = 0); with
    tau_actual = tau_cmd + delta, Vdot_real = xd_err^T Psi (f_cmd - f) = -xd_err^T Psi T delta
    (eq. 33: f_cmd - f = T tau_cmd - T tau_actual)."""
    ctrl = Controller(build_stack(robot, weighting, PSIS[1], tracking=tracking))
    for i, (q, v) in enumerate(random_states(robot, rng, N_STATES)):
        res = ctrl.compute(q, v, 0.45 + 0.3 * i)
        J, Psi, _, xd, _, f, T = _stacked(res)
        lyap = res.lyapunov
        scale = sum(
            tt.entry.weight
            * (np.abs(tt.ev.xd_err) @ (np.abs(tt.f_des) + np.abs(tt.ts.T @ res.tau)))
            for tt in res.tasks
        )
        qdd = robot.forward_dynamics(q, v, res.tau)
        Vdot = rf.actual_rate(res.tasks, qdd, v)
        assert abs(Vdot - lyap.Vdot_cmd) < ID_RTOL * scale
        delta = 5.0 * rng.standard_normal(robot.nv)
        qdd_d = robot.forward_dynamics(q, v, res.tau + delta)
        V_real = rf.actual_rate(res.tasks, qdd_d, v) - lyap.Vdot_cmd
        expected = -xd @ Psi @ T @ delta
        assert abs(V_real - expected) < ID_RTOL * (scale + np.abs(Psi @ xd) @ np.abs(T @ delta))
        assert abs(expected) > NONZERO * np.abs(Psi @ xd) @ np.abs(T @ delta)


def test_actual_rate_matches_fd_of_V(robot, rng):
    """actual_rate is the time derivative of V (eq. 26) along the motion: central difference
    of V(q(t), v(t), t) with q(t) = q + t v + t^2/2 qdd, v(t) = v + t qdd (exact to O(h^2) for
    the derivative). Covers the moving, rotating references (isotropic rotational K)."""
    stack = build_stack(robot, "pwow", PSIS[1], tracking=True)
    ctrl = Controller(stack)
    h = 1e-5
    for i, (q, v) in enumerate(random_states(robot, rng, N_STATES)):
        t = 0.6 + 0.2 * i
        res = ctrl.compute(q, v, t)
        tau = res.tau
        qdd = robot.forward_dynamics(q, v, tau)
        Vdot = rf.actual_rate(res.tasks, qdd, v)

        def V_at(s, q=q, v=v, qdd=qdd, t=t, tau=tau):
            qs = q + s * v + 0.5 * s * s * qdd
            robot.update(qs, v + s * qdd)
            return rf.commanded(stack.evaluate(t + s), tau).V

        Vdot_fd = (V_at(h) - V_at(-h)) / (2 * h)
        scale = sum(
            tt.entry.weight * (np.abs(tt.ev.xd_err) @ (np.abs(tt.f_des) + np.abs(tt.ts.T @ tau)))
            for tt in res.tasks
        )
        assert abs(Vdot - Vdot_fd) < 1e-6 * scale, (Vdot, Vdot_fd, scale)


# ----------------------------------------------------------------------------- user weighting
def test_user_weighting_matrix(robot, rng):
    """A constant user matrix W = Psi (one psi_k per row) is the identity weighting with psi."""
    psi = PSIS[1]
    ref = build_stack(robot, "identity", psi)
    rows = [e.task.dim for e in ref.entries]
    W_user = np.diag(np.repeat(psi, rows))
    ctrl_u = Controller(build_stack(robot, W_user, psi))
    ctrl_i = Controller(ref)
    for q, v in random_states(robot, rng, 2):
        res_u = ctrl_u.compute(q, v)
        res_i = ctrl_i.compute(q, v)
        assert_rel_close(res_u.tau, res_i.tau, ID_RTOL, what="user W = Psi vs identity weighting")
        T = np.vstack([t.ts.T for t in res_u.tasks])
        E = np.eye(T.shape[0]) - T @ np.linalg.solve(T.T @ W_user @ T, T.T @ W_user)
        assert_rel_close(res_u.tradeoff_matrix(), E, ID_RTOL, what="E_T with the user W")


def test_user_weighting_equal_to_pwow_reproduces_pwow(robot, rng):
    """The PWOW matrix Lambda^-1 Psi of one state, given as a constant user matrix, gives the
    PWOW torque at that state (the user matrix is used as is: psi is not applied twice)."""
    ctrl_p = Controller(build_stack(robot, "pwow", PSIS[1]))
    for q, v in random_states(robot, rng, 2):
        res_p = ctrl_p.compute(q, v)
        W = res_p.stacked()[2]
        res_u = Controller(build_stack(robot, W, PSIS[1])).compute(q, v)
        assert_rel_close(res_u.tau, res_p.tau, ID_RTOL, what="user W = PWOW(q)")
        assert_rel_close(res_u.tradeoff_matrix(), res_p.tradeoff_matrix(), ID_RTOL, what="E_T")


def test_fully_decoupled_with_tasks_sharing_joints_gives_finite_torque():
    """FD-PTC of a joint subset plus a posture task over the same joints (names must not collide)."""
    from mptc import robots
    from mptc.tasks import JointTask, PostureTask

    model = robots.load("panda")
    stack = TaskStack(model)
    stack.add(JointTask(model, model.joint_names[:4], name="j4"), MPTCLaw(100, 10))
    stack.add(PostureTask(model), MPTCLaw(10, 1), 0.1)
    fd = fully_decoupled(stack)
    assert len({e.task.name for e in fd.entries}) == 4 + model.nv
    tau = Controller(fd).compute(model.q_reference + 0.1, np.zeros(model.nv), 0.0).tau
    assert np.isfinite(tau).all()


def test_fully_decoupled_evaluates_each_task_once_per_tick(robot, rng):
    """The rows of one task share its evaluation: per tick each parent's write_rows runs once
    (not once per row), and a new state or time is never served from the previous one."""
    stack = build_stack(robot, "pwow", cart=False, tracking=True)
    calls: dict[str, int] = {}
    for e in stack.entries:
        original = e.task.write_rows

        def counted(model, t, out, _orig=original, _name=e.task.name):
            calls[_name] = calls.get(_name, 0) + 1
            _orig(model, t, out)

        e.task.write_rows = counted  # type: ignore[method-assign]
    fd = fully_decoupled(stack)
    ctrl, ref = (
        Controller(fd),
        Controller(fully_decoupled(build_stack(robot, "pwow", cart=False, tracking=True))),
    )
    for i, (q, v) in enumerate(random_states(robot, rng, 3)):
        calls.clear()
        res = ctrl.compute(q, v, 0.1 * i)
        assert calls and all(n == 1 for n in calls.values()), calls
        np.testing.assert_allclose(res.tau, ref.compute(q, v, 0.1 * i).tau, rtol=1e-12, atol=1e-9)
