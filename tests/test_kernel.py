"""The compiled kernel (mptc._kernel) against the numpy path it replaces, term by term.

Every test builds the same tick twice, once with the kernel and once without it
(``kernel.use_kernel``), and compares: the task-space terms and forces of the stacked rows,
the QP cost (generic and PWOW-factored), the QP solution, and the fallback to the numpy
path when a task block needs damping.
"""

from __future__ import annotations

import os
from contextlib import contextmanager

import numpy as np
import pinocchio as pin
import pytest

from mptc import CartesianTask, IDLaw, MPTCLaw, PostureTask, TaskStack, backends, kernel, robots
from mptc.contacts import SurfaceContact
from mptc.controller import Controller, QPController
from mptc.errors import ConfigurationError
from mptc.granularity import MergedTask
from mptc.solvers.qp import QPSolver
from mptc.tasks import AngularMomentumTask, CoMTask, JointTask

pytestmark = pytest.mark.skipif(not kernel.available(), reason="compiled kernel not built")

RTOL = 1e-10  # both paths do the same products in another order: round-off only


@pytest.fixture(scope="module")
def talos():
    return robots.load("talos")


@contextmanager
def kernel_on(flag: bool):
    before = kernel.use_kernel(flag)
    try:
        yield
    finally:
        kernel.use_kernel(before)


def _rel(a, b) -> float:
    return float(np.abs(a - b).max() / max(1.0, np.abs(b).max()))


def _hybrid_stack(model, weighting="pwow"):
    """The walking stack's mix: ID laws (CoM, angular momentum, torso), MPTC posture and feet."""
    s = TaskStack(model, weighting=weighting)
    s.add(CoMTask(model), IDLaw(3000, 1000), 10.0)
    s.add(AngularMomentumTask(model), IDLaw(1, 5, kp=1, kd=5), 0.1)
    s.add(
        CartesianTask(model, "torso_2_link", axes=["rx", "ry", "rz"], name="torso"),
        IDLaw(300, 40),
    )
    legs = [j for j in model.joint_names if j.startswith("leg_")]
    s.add(JointTask(model, legs, name="posture_legs"), MPTCLaw(50, 5), 0.1)
    s.add(PostureTask(model), MPTCLaw(30, 0.5), 0.1)
    for side in ("left", "right"):
        s.add(
            CartesianTask(model, f"{side}_sole_link", name=f"{side}_foot"),
            MPTCLaw([3000] * 3 + [300] * 3, [300] * 3 + [30] * 3),
            100.0,
        )
    return s


def _mptc_stack(model, weighting="pwow"):
    s = TaskStack(model, weighting=weighting)
    s.add(CoMTask(model), MPTCLaw(3000, 1000), 10.0)
    s.add(PostureTask(model), MPTCLaw(50, 5), 0.1)
    for side in ("left", "right"):
        s.add(CartesianTask(model, f"{side}_sole_link", name=f"{side}_foot"), MPTCLaw(3000, 300))
    return s


def _state(model, rng):
    q = pin.integrate(model.model, model.q_reference, 0.05 * rng.standard_normal(model.nv))
    return q, 0.5 * rng.standard_normal(model.nv)


def _both(stack, model, q, v, t=0.2):
    """StackedTerms of the same state with and without the kernel."""
    model.update(q, v)
    stack.evaluate_stacked(t)  # first tick: ID gains matched (always the numpy path)
    with kernel_on(True):
        st_k = stack.evaluate_stacked(t)
    with kernel_on(False):
        st_n = stack.evaluate_stacked(t)
    return st_k, st_n


def test_kernel_is_built_and_used_by_default():
    """CI installs with a compiler: the kernel must be there and on (unless MPTC_KERNEL=0)."""
    assert kernel.available()
    assert kernel.in_use() == (os.environ.get("MPTC_KERNEL", "1") != "0")


@pytest.mark.parametrize("build", [_hybrid_stack, _mptc_stack], ids=["hybrid", "mptc"])
@pytest.mark.parametrize("weighting", ["pwow", "identity", "acceleration"])
def test_stacked_terms_equal_the_numpy_path(talos, rng, build, weighting):
    stack = build(talos, weighting)
    for _ in range(3):
        q, v = _state(talos, rng)
        st_k, st_n = _both(stack, talos, q, v)
        assert st_k.ts.Lc is not None and st_n.ts.Lc is None  # each path really ran
        for name in ("JMinv", "Li", "Mk", "T", "Qv", "Ck"):
            assert _rel(getattr(st_k.ts, name), getattr(st_n.ts, name)) < RTOL, name
        assert st_k.ts.damped == st_n.ts.damped == [False] * len(stack.entries)
        for name in ("f_des", "f_passive", "W"):
            assert _rel(getattr(st_k, name), getattr(st_n, name)) < RTOL, name
        for name in ("coriolis_accel", "T_tau_g"):
            assert _rel(getattr(st_k.ts, name), getattr(st_n.ts, name)) < RTOL, name
        # Lc packs the lower Cholesky factors of the task blocks of Li
        i = 0
        for a, b in st_k.layout.bounds:
            d = b - a
            Lk = st_k.ts.Lc[i : i + d * d].reshape(d, d)
            i += d * d
            assert np.array_equal(Lk, np.tril(Lk))
            assert _rel(Lk @ Lk.T, st_k.ts.Li[a:b, a:b]) < RTOL
        assert i == st_k.ts.Lc.size


def test_qp_cost_and_solution_equal_the_numpy_path(talos, rng):
    contacts = [
        SurfaceContact(talos, f"{s}_sole_link", 0.18, 0.11, name=f"{s}_sole")
        for s in ("left", "right")
    ]
    ctrl = QPController(_hybrid_stack(talos), contacts)
    qp = ctrl.qp
    for _ in range(3):
        q, v = _state(talos, rng)
        st_k, st_n = _both(ctrl.stack, talos, q, v)
        terms = talos.terms
        act = qp.actuation()
        U = act.U
        m = talos
        lay = st_k.layout
        compiled = kernel._compiled
        H_pwow, g_pwow = compiled.qp_cost_pwow(
            st_k.ts.JMinv, st_k.ts.Lc, lay.sizes, lay.psi_rows, U[:, m.n_act :].T.copy(),
            m.n_base, st_k.f_des, 0.0,
        )  # fmt: skip
        H_gen, g_gen = compiled.qp_cost(st_k.T, U, st_k.W, st_k.f_des, 0.0)
        with kernel_on(True):
            sol_k = qp.solve(st_k, terms, 0.0)
        Tu = st_n.T @ U
        H_np = 2.0 * Tu.T @ st_n.W @ Tu
        g_np = -2.0 * Tu.T @ st_n.W @ st_n.f_des
        for H, g in ((H_pwow, g_pwow), (H_gen, g_gen)):
            assert np.array_equal(H, H.T)
            assert _rel(H, H_np) < 1e-9 and _rel(g, g_np) < 1e-9
        # the regularisation R = eps tr(H) / n_u I, added by the kernel
        H_reg, _ = compiled.qp_cost(st_k.T, U, st_k.W, st_k.f_des, 1e-3)
        R = 1e-3 * np.trace(H_gen) / H_gen.shape[0] * np.eye(H_gen.shape[0])
        assert _rel(H_reg - H_gen, R) < 1e-12
        with kernel_on(False):
            sol_n = qp.solve(st_n, terms, 0.0)
        assert sol_k.status == sol_n.status == "ok"
        assert _rel(sol_k.u, sol_n.u) < 1e-6
        # the kernel path forms tau = S^T tau_j + L^T w without U; U on demand is eq. (48)
        assert sol_k.actuation._U is None and np.array_equal(sol_k.U, U)
        assert _rel(sol_k.tau, U @ sol_k.u) < 1e-12


def test_pwow_cost_on_a_fixed_base_robot(load_robot, rng):
    """n_base = 0 and no contact columns: the PWOW cost is 2 J_u^T Psi M_k J_u with U = I."""
    leg = load_robot("talos_left_leg")
    stack = TaskStack(leg)
    stack.add(CartesianTask(leg, "left_sole_link", axes=["x", "y", "z"]), MPTCLaw(100, 20), 2.0)
    stack.add(PostureTask(leg), MPTCLaw(10, 1), 0.5)
    qp = QPSolver(leg, [])
    q = pin.integrate(leg.model, leg.q_reference, 0.2 * rng.standard_normal(leg.nv))
    st_k, st_n = _both(stack, leg, q, rng.standard_normal(leg.nv))
    with kernel_on(True):
        sol_k = qp.solve(st_k, leg.terms, 0.0)
    with kernel_on(False):
        sol_n = qp.solve(st_n, leg.terms, 0.0)
    assert sol_k.status == sol_n.status == "ok"
    assert _rel(sol_k.tau, sol_n.tau) < 1e-6


def test_a_block_that_needs_damping_takes_the_numpy_path(talos, rng):
    """Two tasks on the same frame axis make a rank-deficient block: the kernel declines
    (returns None) and the tick is the numpy path's, damping included."""
    stack = TaskStack(talos)
    row = [CartesianTask(talos, "torso_2_link", axes=["x"], name=f"x{i}") for i in (1, 2)]
    stack.add(MergedTask(row, name="twice"), MPTCLaw(10, 1))
    stack.add(PostureTask(talos), MPTCLaw(50, 5), 0.1)
    q, v = _state(talos, rng)
    talos.update(q, v)
    st = stack.evaluate_stacked(0.0)
    args = (
        talos.terms.Minv, talos.terms.C, talos.terms.tau_g, v,
        np.concatenate((st.J, st.Jdot)),
        np.concatenate((st.x_err, st.xd_err, st.xd_ref, st.xdd_ref)),
        st.layout.sizes, *st.layout.kernel_gains(), 1e-8,
    )  # fmt: skip
    assert kernel._compiled.stacked_terms(*args) is None
    st_k, st_n = _both(stack, talos, q, v)
    assert st_k.ts.damped[0] and st_k.ts.Lc is None  # numpy path, damped block
    assert _rel(st_k.f_des, st_n.f_des) == 0.0


def test_use_kernel_switches_the_default_and_refuses_when_not_built(monkeypatch, talos):
    """use_kernel sets the backend of controllers made afterwards; a controller keeps its own."""
    stack = _mptc_stack(talos)
    solver = QPSolver(talos, [])
    with kernel_on(False):
        assert not kernel.in_use() and backends.default_name() == "numpy"
        numpy_ctrl = Controller(stack, solver)
        with kernel_on(True):
            assert kernel.in_use() and Controller(stack, solver).backend.name == "compiled"
            assert numpy_ctrl.backend.name == "numpy"  # chosen once, when it was made
    assert Controller(stack, solver, backend="numpy").backend is backends.NUMPY
    with pytest.raises(ConfigurationError, match="unknown backend"):
        Controller(stack, solver, backend="gpu")
    monkeypatch.setattr(kernel, "_compiled", None)
    monkeypatch.setattr(backends, "_compiled", None)
    assert not kernel.available() and not backends.compiled_available()
    with pytest.raises(RuntimeError, match="not built"):
        kernel.use_kernel(True)
    with pytest.raises(ConfigurationError, match="compiled backend is not available"):
        Controller(stack, solver, backend="compiled")


def test_a_kernel_built_from_another_source_is_refused(monkeypatch, tmp_path):
    """A failed rebuild leaves the old module behind: it must not run against the new source."""
    src = tmp_path / "_kernel.cpp"
    src.write_text("// another version\n")
    monkeypatch.setattr(kernel, "_SOURCE", src)
    with pytest.warns(RuntimeWarning, match="another version"):
        assert kernel._load() is None
    monkeypatch.setattr(kernel, "_SOURCE", tmp_path / "absent.cpp")  # a wheel ships no source
    assert kernel._load() is not None


def test_inconsistent_sizes_are_a_value_error_not_a_crash(talos, rng):
    """The compiled functions check their shapes (out-of-bounds reads would corrupt memory)."""
    q, v = _state(talos, rng)
    stack = _mptc_stack(talos)
    talos.update(q, v)
    st = stack.evaluate_stacked(0.0)
    lay = st.layout
    JJ = np.concatenate((st.J, st.Jdot))
    buf = np.concatenate((st.x_err, st.xd_err, st.xd_ref, st.xdd_ref))
    terms = talos.terms
    gains, pmask = lay.kernel_gains()
    good = (terms.Minv, terms.C, terms.tau_g, v, JJ, buf, lay.sizes, gains, pmask, 1e-8)
    compiled = kernel._compiled
    assert compiled.stacked_terms(*good) is not None
    for i, bad in ((5, buf[:-1]), (6, lay.sizes[:-1]), (7, gains[:-1]), (3, v[:5])):
        args = list(good)
        args[i] = bad
        with pytest.raises(ValueError, match="inconsistent sizes|gains"):
            compiled.stacked_terms(*args)
    with pytest.raises(ValueError, match="inconsistent sizes"):
        compiled.qp_cost(st.T, np.eye(talos.nv), st.W, st.f_des[:-1], 0.0)
    with pytest.raises(ValueError, match="inconsistent sizes"):
        compiled.qp_cost_pwow(
            st.ts.JMinv, np.zeros(3), lay.sizes, lay.psi_rows, np.zeros((0, talos.nv)), 6,
            st.f_des, 0.0,
        )  # fmt: skip


def test_qp_cost_pwow_checks_block_sizes(talos, rng):
    """Negative or zero block sizes never reach BLAS (issue 12): sizes that sum to the right
    row count but contain a block <= 0, or that do not sum to it, are a ValueError."""
    q, v = _state(talos, rng)
    stack = _mptc_stack(talos)
    talos.update(q, v)
    with kernel_on(True):  # Lc comes from the kernel's stacked terms
        st = stack.evaluate_stacked(0.0)
    lay = st.layout
    compiled = kernel._compiled
    L = np.zeros((0, talos.nv))
    good = [st.ts.JMinv, st.ts.Lc, list(lay.sizes), lay.psi_rows, L, 6, st.f_des, 1e-9]
    H, g = compiled.qp_cost_pwow(*good)
    assert np.isfinite(H).all() and np.isfinite(g).all()
    n = lay.n
    for sizes in ([n + 2, -2], [0, n], [n, 0], [-n, 2 * n]):
        args = list(good)
        args[2] = sizes
        args[1] = np.zeros(sum(d * d for d in sizes))  # a packed length that fits the sizes
        with pytest.raises(ValueError, match="block sizes must be > 0"):
            compiled.qp_cost_pwow(*args)
    for i, bad in ((2, [n + 1]), (3, lay.psi_rows[:-1]), (6, st.f_des[:-1]), (5, -1)):
        args = list(good)
        args[i] = bad
        with pytest.raises(ValueError, match="inconsistent sizes"):
            compiled.qp_cost_pwow(*args)
