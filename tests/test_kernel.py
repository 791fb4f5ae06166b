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


# ------------------------------------------------------------------ variants
# setup.py builds the portable mptc._kernel and, on x86-64, mptc._kernel_v3 (x86-64-v3);
# mptc.kernel loads v3 when the CPU / OS supports it, MPTC_KERNEL_VARIANT forces one.

ALL_V3 = dict.fromkeys(kernel.V3_FEATURES, True)


@pytest.fixture
def reload_kernel(monkeypatch):
    """kernel._load() run again under the test's patches; kernel's state restored after."""
    for name in ("_not_loaded", "_variant", "_variant_reason"):
        monkeypatch.setattr(kernel, name, getattr(kernel, name))
    monkeypatch.delenv(kernel.VARIANT_ENV, raising=False)

    def load(features=None, env=None):
        if features is not None:
            monkeypatch.setattr(kernel, "_cpu_features", lambda mod: features)
        if env is not None:
            monkeypatch.setenv(kernel.VARIANT_ENV, env)
        return kernel._load()

    return load


def _v3_built() -> bool:
    import importlib.util

    return importlib.util.find_spec("mptc._kernel_v3") is not None


def test_the_variant_follows_the_cpu_features(reload_kernel):
    from mptc import _kernel

    if _kernel.variant == "native":
        pytest.skip("MPTC_NATIVE_KERNEL=1 build: one variant")
    mod = reload_kernel(ALL_V3 | {"avx2": False, "fma": False})
    assert mod is _kernel and kernel._variant == "portable"
    assert kernel._variant_reason == "the CPU / OS lacks avx2, fma of x86-64-v3"
    mod = reload_kernel(ALL_V3 | {"os_avx_state": False})  # AVX registers not saved by the OS
    assert mod is _kernel and "os_avx_state" in kernel._variant_reason
    assert reload_kernel({}) is _kernel and kernel._variant_reason == "not an x86-64 CPU"
    mod = reload_kernel(ALL_V3)
    if _v3_built():
        from mptc import _kernel_v3

        assert mod is _kernel_v3 and kernel._variant == "v3"
        assert kernel._variant_reason == "the CPU supports x86-64-v3"
        assert _kernel_v3.variant == "v3" and "-march=x86-64-v3" in _kernel_v3.build_flags()
    else:
        assert mod is _kernel and "v3 variant is not built" in kernel._variant_reason


def test_the_loaded_variant_is_the_one_this_cpu_supports():
    """As imported (no forcing): v3 exactly when built and every feature is there."""
    from mptc import _kernel

    if os.environ.get(kernel.VARIANT_ENV) or _kernel.variant == "native":
        pytest.skip("variant forced or native build")
    features = dict(_kernel.cpu_features())
    want = "v3" if _v3_built() and features and all(features.values()) else "portable"
    st = kernel.status()
    assert st.variant == want and kernel.compiled_module().variant == want
    assert st.build_flags == kernel.compiled_module().build_flags()
    if features:
        assert set(features) == set(kernel.V3_FEATURES)


def test_mptc_kernel_variant_forces_one(reload_kernel):
    from mptc import _kernel

    if _kernel.variant == "native":
        pytest.skip("MPTC_NATIVE_KERNEL=1 build: one variant")
    assert reload_kernel(ALL_V3, env="portable") is _kernel
    assert kernel._variant_reason == "forced by MPTC_KERNEL_VARIANT=portable"
    with pytest.raises(RuntimeError, match="MPTC_KERNEL_VARIANT=v3, but the CPU / OS lacks fma"):
        reload_kernel(ALL_V3 | {"fma": False}, env="v3")
    with pytest.raises(RuntimeError, match="MPTC_KERNEL_VARIANT=v3, but not an x86-64 CPU"):
        reload_kernel({}, env="v3")
    with pytest.raises(RuntimeError, match="expected 'portable', 'v3'"):
        reload_kernel(ALL_V3, env="avx512")
    if _v3_built():
        from mptc import _kernel_v3

        assert reload_kernel(ALL_V3, env="v3") is _kernel_v3
        assert kernel._variant_reason == "forced by MPTC_KERNEL_VARIANT=v3"


def test_mptc_kernel_variant_in_a_fresh_process():
    """The variable is read when mptc is imported; a v3 the CPU lacks fails the import."""
    import subprocess
    import sys

    from mptc import _kernel

    features = dict(_kernel.cpu_features())
    code = "from mptc import kernel; st = kernel.status(); print(st.variant, st.build_flags)"
    env = {k: v for k, v in os.environ.items() if k != "MPTC_KERNEL"}
    for forced in ("portable", "v3"):
        out = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True,
            env=env | {kernel.VARIANT_ENV: forced},
        )  # fmt: skip
        if forced == "v3" and not (features and all(features.values()) and _v3_built()):
            assert out.returncode != 0 and "MPTC_KERNEL_VARIANT=v3, but" in out.stderr
            continue
        assert out.returncode == 0, out.stderr
        variant, flags = out.stdout.split(maxsplit=1)
        if _kernel.variant != "native":
            assert variant == forced
            assert ("-march=x86-64-v3" in flags) == (forced == "v3")


def test_a_stale_v3_variant_falls_back_to_the_portable_one(monkeypatch, reload_kernel):
    from mptc import _kernel

    if not _v3_built():
        pytest.skip("no v3 variant built")
    import importlib

    real = importlib.import_module

    class Stale:
        source_sha256 = "0" * 64
        variant = "v3"

    monkeypatch.setattr(
        kernel.importlib, "import_module",
        lambda name: Stale if name == "mptc._kernel_v3" else real(name),
    )  # fmt: skip
    monkeypatch.setattr(kernel, "_SOURCE", kernel._SOURCE.with_name("absent.cpp"))  # a wheel
    with pytest.warns(RuntimeWarning, match="x86-64-v3 kernel"):
        assert reload_kernel(ALL_V3) is _kernel
    assert kernel._variant == "portable" and "stale" in kernel._variant_reason
    with pytest.raises(RuntimeError, match="x86-64-v3 kernel is stale"):
        reload_kernel(ALL_V3, env="v3")


def _balance_inputs(talos):
    """The kernel's arguments over QP ticks of the Talos balance stack (bench_qp_tick.py's:
    CoM, angular momentum, torso, posture, both feet; both soles in contact)."""
    from mptc.tasks import AngularMomentumTask, CoMTask

    s = TaskStack(talos)
    s.add(CoMTask(talos), MPTCLaw(3000, 1000), 10.0)
    s.add(AngularMomentumTask(talos), IDLaw(1, 5, kp=1, kd=5), 0.1)
    s.add(
        CartesianTask(talos, "torso_2_link", axes=["rx", "ry", "rz"], name="torso"),
        MPTCLaw(300, 40),
    )
    s.add(PostureTask(talos), MPTCLaw(50, 5), 0.1)
    for side in ("left", "right"):
        s.add(
            CartesianTask(talos, f"{side}_sole_link", name=f"{side}_foot"),
            MPTCLaw([3000] * 3 + [300] * 3, [300] * 3 + [30] * 3),
            100.0,
        )
    sole = (0.18, 0.11)  # bench_qp_tick.SOLE
    contacts = [SurfaceContact(talos, f"{side}_sole_link", *sole, name=f"{side}_sole")
                for side in ("left", "right")]  # fmt: skip
    with kernel_on(True):
        ctrl = QPController(s, contacts)
    backend = ctrl.backend
    calls: dict[str, list[tuple]] = {"stacked_terms": [], "qp_cost_pwow": [], "qp_cost": []}
    for key in calls:
        fn = getattr(backend, key)

        def record(*args, _key=key, _fn=fn):
            calls[_key].append(tuple(np.copy(a) if isinstance(a, np.ndarray) else a for a in args))
            return _fn(*args)

        setattr(backend, key, record)
    rng = np.random.default_rng(7)
    for i in range(20):
        q, v = _state(talos, rng)
        ctrl.compute(q, v, t=1e-3 * i)
    return calls


def _max_rel(a, b) -> float:
    if isinstance(a, tuple):
        return max(_max_rel(x, y) for x, y in zip(a, b, strict=True))
    return _rel(np.asarray(a), np.asarray(b))


@pytest.mark.skipif(not _v3_built(), reason="no x86-64-v3 variant built (not x86-64?)")
def test_both_variants_agree_on_the_talos_balance_stack(talos):
    from mptc import _kernel, _kernel_v3

    features = dict(_kernel.cpu_features())
    if not (features and all(features.values())):
        pytest.skip("this CPU cannot run the x86-64-v3 variant")
    assert _kernel_v3.source_sha256 == _kernel.source_sha256
    calls = _balance_inputs(talos)
    assert len(calls["stacked_terms"]) == 20 and len(calls["qp_cost_pwow"]) == 20
    for key, inputs in calls.items():
        for args in inputs:
            a, b = getattr(_kernel, key)(*args), getattr(_kernel_v3, key)(*args)
            assert (a is None) == (b is None)
            if a is not None:
                assert _max_rel(b, a) < 1e-12, key
    # the generic QP cost (not called with PWOW): the balance stack's T and f_des, a dense W
    rng = np.random.default_rng(3)
    for args in calls["stacked_terms"][:5]:
        _, _, _, T, _, _, _, _, f, _ = _kernel.stacked_terms(*args)
        U = np.eye(T.shape[1])[:, 6:]
        W = _spd(rng, T.shape[0])
        H1, g1 = _kernel.qp_cost(T, U, W, f, 1e-9)
        H2, g2 = _kernel_v3.qp_cost(T, U, W, f, 1e-9)
        assert _rel(H2, H1) < 1e-12 and _rel(g2, g1) < 1e-12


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


# ------------------------------------------------------------------ structure paths
# The kernel finds, per task block and per tick, the columns where J_k is nonzero and whether
# its rows are unit selections, and uses reduced products (see _kernel.cpp). These tests feed
# it synthetic Jacobians with every kind of structure and compare with the numpy path
# (mptc.taskspace.stacked_task_space, the law forces written out) to RTOL.


def _spd(rng, n, cond=10.0):
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return (Q * np.geomspace(1.0, cond, n)) @ Q.T


def _reference(Minv, C, tau_g, v, J, Jdot, buf, sizes, gains, pmask):
    """The numpy path of stacked_terms: task-space terms and the forces of eq. 17 / 52."""
    from mptc.taskspace import stacked_task_space

    n = J.shape[0]
    bounds, a = [], 0
    for d in sizes:
        bounds.append((a, a + d))
        a += d
    mask = np.zeros((n, n))
    for a, b in bounds:
        mask[a:b, a:b] = 1.0
    xd = buf[n : 2 * n]
    ts = stacked_task_space(Minv, C, J, Jdot, v, bounds, mask, tau_g, xd)
    f = np.empty(n)
    g = 0
    for a, b in bounds:
        d = b - a
        AB = gains[g : g + 2 * d * d].reshape(d, 2 * d)
        g += 2 * d * d
        r = AB[:, :d] @ buf[a:b] + AB[:, d:] @ xd[a:b]
        Mk = ts.Mk[a:b, a:b]
        acc = ts.Qv[a:b] + buf[3 * n + a : 3 * n + b]
        if pmask[a]:
            f[a:b] = r + ts.T_tau_g[a:b] + Mk @ (acc + ts.coriolis_accel[a:b])
        else:
            f[a:b] = ts.T_tau_g[a:b] + Mk @ (acc + r)
    return ts, f


def _check_structured(rng, blocks, nv=14, pmask_rows=None):
    """blocks: list of (J_k, Jdot_k); compares every output of stacked_terms and both QP
    costs with the numpy path."""
    J = np.concatenate([b[0] for b in blocks])
    Jdot = np.concatenate([b[1] for b in blocks])
    sizes = [b[0].shape[0] for b in blocks]
    n = J.shape[0]
    Minv = np.linalg.inv(_spd(rng, nv, 50.0))
    C = rng.standard_normal((nv, nv))
    tau_g, v = rng.standard_normal(nv), rng.standard_normal(nv)
    buf = rng.standard_normal(4 * n)
    gains = np.concatenate([rng.standard_normal(2 * d * d) for d in sizes])
    pmask = np.concatenate(
        [np.full(d, float(k % 2 == 0 if pmask_rows is None else pmask_rows[k]))
         for k, d in enumerate(sizes)]
    )  # fmt: skip
    out = kernel._compiled.stacked_terms(
        Minv, C, tau_g, v, np.concatenate((J, Jdot)), buf, sizes, gains, pmask, 1e-8
    )
    assert out is not None
    JMinv, Li, Mk, T, Qv, T_tau_g, base, y, f, Lc = out
    ts, f_ref = _reference(Minv, C, tau_g, v, J, Jdot, buf, sizes, gains, pmask)
    from mptc.taskspace import block_index

    bounds, a = [], 0
    for d in sizes:
        bounds.append((a, a + d))
        a += d
    idx = block_index(bounds)
    assert _rel(JMinv, ts.JMinv) < RTOL
    assert _rel(Li, ts.Li.ravel()[idx]) < RTOL
    assert _rel(Mk, ts.Mk.ravel()[idx]) < RTOL
    assert _rel(T, ts.T) < RTOL
    assert _rel(Qv, ts.Qv) < RTOL
    assert _rel(T_tau_g, ts.T_tau_g) < RTOL
    assert _rel(y, ts.coriolis_accel) < RTOL
    assert _rel(f, f_ref) < RTOL
    # the QP costs: PWOW from Lc, and the generic one with the PWOW W, against numpy
    n_base = 3
    nw = 4
    L = np.zeros((nw, nv))
    L[:, :n_base] = rng.standard_normal((nw, n_base))
    L[:, nv - 2 :] = rng.standard_normal((nw, 2))
    U = np.concatenate((np.eye(nv)[:, n_base:], L.T), axis=1)
    psi_rows = np.concatenate([np.full(d, 0.5 + k) for k, d in enumerate(sizes)])
    W = ts.Li * np.outer(psi_rows, np.ones(n))
    Tu = ts.T @ U
    H_np = 2.0 * Tu.T @ W @ Tu
    g_np = -2.0 * Tu.T @ W @ f_ref
    H1, g1 = kernel._compiled.qp_cost_pwow(JMinv, Lc, sizes, psi_rows, L, n_base, f, 0.0)
    H2, g2 = kernel._compiled.qp_cost(T, U, W, f, 0.0)
    for H, g in ((H1, g1), (H2, g2)):
        assert np.array_equal(H, H.T)
        assert _rel(H, H_np) < 1e-9 and _rel(g, g_np) < 1e-9


def _dense(rng, d, nv):
    return rng.standard_normal((d, nv))


def _on_columns(rng, d, nv, cols):
    out = np.zeros((d, nv))
    out[:, cols] = rng.standard_normal((d, len(cols)))
    return out


def _selection(nv, cols):
    out = np.zeros((len(cols), nv))
    out[np.arange(len(cols)), cols] = 1.0
    return out


def test_structure_selection_sparse_and_dense_blocks(rng):
    nv = 14
    blocks = [
        (_dense(rng, 3, nv), _dense(rng, 3, nv)),  # CoM-like: dense
        (_selection(nv, [5, 7, 3, 12, 9]), np.zeros((5, nv))),  # posture: unit selection
        (_on_columns(rng, 6, nv, [0, 1, 2, 8, 9, 10, 11]),  # foot: base + one leg
         _on_columns(rng, 6, nv, [0, 2, 9])),
        (_selection(nv, [13]), np.zeros((1, nv))),  # a 1-row selection
        (_on_columns(rng, 1, nv, [4]), np.zeros((1, nv))),  # 1 row, one column, not 1.0
    ]  # fmt: skip
    _check_structured(rng, blocks, nv)


def test_structure_zero_column_in_one_task_but_not_another(rng):
    nv = 12
    Ja = _dense(rng, 3, nv)
    Ja[:, 4] = 0.0  # exact zero column in task a
    Jb = _dense(rng, 6, nv)  # dense in task b, including column 4
    Jc = _dense(rng, 2, nv)
    Jc[:, [0, 4, 11]] = 0.0
    blocks = [(Ja, _dense(rng, 3, nv)), (Jb, np.zeros((6, nv))), (Jc, _dense(rng, 2, nv))]
    _check_structured(rng, blocks, nv)


def test_structure_rows_that_look_like_selections(rng):
    """Rows with one nonzero that is not 1.0, a 1.0 beside other entries, -1.0, mixed
    selection and dense rows in one block, and selections in a 3- and 6-row block."""
    nv = 10
    near = np.zeros((3, nv))
    near[0, 2] = 1.0
    near[1, 5] = 1.0 + 1e-15  # not exactly 1.0
    near[2, 7] = 1.0
    plus = _selection(nv, [1, 3, 6])
    plus[1, 8] = 0.25  # a 1.0 and another entry
    minus = _selection(nv, [0, 4, 9])
    minus[2, 9] = -1.0
    mixed = np.concatenate((_selection(nv, [2, 3]), _dense(rng, 2, nv)))
    blocks = [
        (near, np.zeros((3, nv))),
        (plus, _dense(rng, 3, nv)),
        (minus, np.zeros((3, nv))),
        (mixed, _dense(rng, 4, nv)),
        (_selection(nv, [9, 0, 5]), np.zeros((3, nv))),
        (_selection(nv, [1, 2, 3, 4, 6, 8]), _on_columns(rng, 6, nv, [0])),
    ]
    _check_structured(rng, blocks, nv)


@pytest.mark.parametrize("d", range(1, 13))
def test_structure_blocks_of_every_size(rng, d):
    """Blocks of size 1..12 in each form: dense, sparse on a few columns, selection."""
    nv = 16
    cols = sorted(rng.choice(nv, size=min(nv, d + 2), replace=False).tolist())
    blocks = [
        (_dense(rng, d, nv), _dense(rng, d, nv)),
        (_on_columns(rng, d, nv, cols), _on_columns(rng, d, nv, cols[:2])),
        (_selection(nv, rng.choice(nv, size=d, replace=False).tolist()), np.zeros((d, nv))),
    ]
    _check_structured(rng, blocks, nv, pmask_rows=[1, 0, 1])


def test_structure_a_block_that_needs_damping(rng):
    """A zero row, a repeated selection row and two identical sparse rows: each makes its
    Li_k singular; the kernel declines (None) instead of using a reduced product on it."""
    nv = 12
    Minv = np.linalg.inv(_spd(rng, nv))
    C = rng.standard_normal((nv, nv))
    tau_g, v = rng.standard_normal(nv), rng.standard_normal(nv)
    good = _dense(rng, 3, nv)
    zero_row = _on_columns(rng, 3, nv, [1, 2])
    zero_row[1] = 0.0
    repeated = _selection(nv, [4, 4, 6])
    twin = _on_columns(rng, 2, nv, [3, 5])
    twin[1] = twin[0]
    for bad in (zero_row, repeated, twin, np.zeros((2, nv))):
        J = np.concatenate((good, bad))
        n = J.shape[0]
        sizes = [3, bad.shape[0]]
        gains = np.concatenate([rng.standard_normal(2 * d * d) for d in sizes])
        out = kernel._compiled.stacked_terms(
            Minv, C, tau_g, v, np.concatenate((J, np.zeros_like(J))), rng.standard_normal(4 * n),
            sizes, gains, np.ones(n), 1e-8,
        )  # fmt: skip
        assert out is None


def test_structure_qp_cost_with_a_dense_and_a_block_diagonal_weighting(rng):
    """qp_cost splits W into its diagonal blocks from its zero pattern and copies U's unit
    columns: check a dense W, a diagonal W, a W with a coupling entry only below the
    diagonal, and a dense U."""
    n, nv = 11, 9
    T = rng.standard_normal((n, nv))
    f = rng.standard_normal(n)
    U_sel = np.concatenate((np.eye(nv)[:, 3:], rng.standard_normal((nv, 2))), axis=1)
    U_sel[4:7, -1] = 0.0
    Ws = [_spd(rng, n), np.diag(rng.uniform(0.5, 2.0, n))]
    blocky = np.zeros((n, n))
    for a, b in ((0, 3), (3, 4), (4, 10), (10, 11)):
        blocky[a:b, a:b] = _spd(rng, b - a)
    lower = blocky.copy()
    lower[8, 1] = 1e-3  # couples blocks 0 and 2 below the diagonal only (W not symmetric)
    Ws += [blocky, lower]
    for U in (U_sel, rng.standard_normal((nv, 7))):
        for W in Ws:
            H, g = kernel._compiled.qp_cost(T, U, W, f, 0.0)
            Tu = T @ U
            H_np = Tu.T @ W @ Tu
            H_np = H_np + H_np.T
            g_np = -2.0 * Tu.T @ W @ f
            assert np.array_equal(H, H.T)
            assert _rel(H, H_np) < 1e-12 and _rel(g, g_np) < 1e-12


def test_joint_limit_bounds_and_excess_equal_the_numpy_reference(rng):
    """The compiled joint-limit stage (bounds on qdd, the one-step excess) is the numpy
    reference's, also outside the limits and for joints without position limits."""
    from mptc.solvers.limits import JointLimits

    model = robots.load("talos")
    jl = JointLimits(model, 1e-3)
    compiled = backends.get("compiled")
    for scale in (0.1, 1.0, 3.0):  # 3 rad: far outside some limits
        q = pin.integrate(model.model, model.q_reference, scale * rng.standard_normal(model.nv))
        v = 5 * scale * rng.standard_normal(model.nv)
        qdd = 100 * rng.standard_normal(model.nv)
        for mask in (None, rng.uniform(size=jl.n_rows) < 0.3):
            lo_n, hi_n = jl.bounds(q, v, mask)
            lo_c, hi_c = jl.bounds(q, v, mask, compiled)
            np.testing.assert_allclose(lo_c, lo_n, rtol=1e-12, atol=1e-9)
            np.testing.assert_allclose(hi_c, hi_n, rtol=1e-12, atol=1e-9)
            assert (lo_c <= hi_c).all()
        ex_n, ex_c = jl.excess(qdd, q, v), jl.excess(qdd, q, v, compiled)
        np.testing.assert_allclose(ex_c, ex_n, rtol=1e-12, atol=1e-12)
    vel_only = JointLimits(model, 1e-3, position=False)
    q, v, qdd = model.q_reference, rng.standard_normal(model.nv), rng.standard_normal(model.nv)
    np.testing.assert_allclose(
        vel_only.excess(qdd, q, v, compiled), vel_only.excess(qdd, q, v), rtol=1e-12, atol=1e-12
    )
    mod = kernel.compiled_module()
    with pytest.raises(ValueError, match="inconsistent sizes"):
        mod.joint_limit_excess(qdd[:3], q[:4], v[:4], q[:4], q[:4], q[:4], q[:4], 1e-3, True)
    with pytest.raises(ValueError, match="dt must be > 0"):
        mod.joint_acceleration_bounds(q[:3], v[:3], q[:3], q[:3], q[:3], q[:3], 0.0)


@pytest.mark.parametrize("robot", ["talos", "panda"])
def test_both_backends_give_the_same_commands_within_torque_and_joint_limits(robot, rng):
    """Whole controllers on the compiled and on the numpy backend, with effort and joint
    limits (the joint-limit stage compiled on one, numpy on the other), at states where
    limits bind: the same status on every tick and the same torques to the QP's tolerance."""
    from mptc.solvers import JointLimits, PinvSolver

    model = robots.load(robot)
    jl = JointLimits(model, 1e-3)
    if robot == "talos":
        contacts = [
            SurfaceContact(model, f"{s}_sole_link", 0.18, 0.11, name=f"{s}_sole")
            for s in ("left", "right")
        ]
        make = lambda b: QPController(  # noqa: E731
            _hybrid_stack(model), contacts, joint_limits=jl, tick_backend=b
        )
    else:
        stack = TaskStack(model)
        stack.add(CartesianTask(model, "panda_hand", name="hand"), MPTCLaw(800, 80))
        stack.add(PostureTask(model), MPTCLaw(10, 1), 0.1)
        make = lambda b: Controller(  # noqa: E731
            stack, PinvSolver(model, joint_limits=jl), backend=b
        )
    fast, ref = make("compiled"), make("numpy")
    limited = 0
    for i in range(8):
        q = pin.integrate(model.model, model.q_reference, 0.3 * rng.standard_normal(model.nv))
        v = 2.0 * rng.standard_normal(model.nv)
        a, b = fast.compute(q, v, 1e-3 * i), ref.compute(q, v, 1e-3 * i)
        assert a.status == b.status
        assert _rel(a.tau, b.tau) < 1e-6, (i, a.status)
        limited = fast.solver.limited_ticks
    assert limited > 0 and fast.solver.limited_ticks == ref.solver.limited_ticks
