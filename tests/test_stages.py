"""The stages of the tick (docs/architecture.md): a new law is one class, a user weighting
matrix is kept by the granularity helpers, tasks write their rows once."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import random_states
from mptc import Controller, JointTask, MPTCLaw, PostureTask, TaskStack, kernel
from mptc.errors import GainError
from mptc.granularity import fully_coupled, fully_decoupled, with_law
from mptc.laws import Law, LawRows
from mptc.weighting import MatrixWeighting


class DampingLaw(Law):
    """A toy law, written here only: f_des = T tau_g + M_k Q_k v + (C_k + D_k) xd_err, i.e.
    eq. (17) without stiffness and reference acceleration (pure damping with gravity and
    Coriolis compensation)."""

    kind = "damping"

    @classmethod
    def desired_forces(cls, rows: LawRows) -> np.ndarray:
        f = rows.gain("D").dot(rows.xd_err)
        f += rows.T_tau_g
        f += rows.Mk.dot(rows.Qv + rows.coriolis_accel)
        return f


@pytest.mark.parametrize("compiled", [True, False])
def test_a_new_law_is_one_class(talos_leg, rng, compiled):
    """DampingLaw needs no change of the stack, the solvers or the kernel, runs next to MPTC
    tasks on both code paths, and equals MPTC with K = 0 and a constant reference."""
    if compiled and not kernel.available():
        pytest.skip("compiled kernel not built")
    j = talos_leg.joint_names
    toy, mptc = TaskStack(talos_leg), TaskStack(talos_leg)
    toy.add(JointTask(talos_leg, j[:3], name="A"), DampingLaw(K=1.0, D=7.0))
    toy.add(JointTask(talos_leg, j[3:], name="B"), MPTCLaw(40.0, 2.0))
    mptc.add(JointTask(talos_leg, j[:3], name="A"), MPTCLaw(1e-12, 7.0))
    mptc.add(JointTask(talos_leg, j[3:], name="B"), MPTCLaw(40.0, 2.0))
    before = kernel.use_kernel(compiled) if kernel.available() else False
    try:
        for q, v in random_states(talos_leg, rng, 3):
            a = Controller(toy).compute(q, v)
            b = Controller(mptc).compute(q, v)
            st = a.stacked_terms
            # rows of A: no stiffness term (x_err is not zero at a random state)
            assert np.abs(st.x_err[:3]).max() > 1e-3
            np.testing.assert_allclose(a.tau, b.tau, rtol=1e-8, atol=1e-8)
            # the monitor still measures A against its impedance (eq. 17 with K = 1)
            assert not np.allclose(st.f_passive[:3], st.f_des[:3])
    finally:
        if kernel.available():
            kernel.use_kernel(before)


def test_user_weighting_is_kept_by_granularity_helpers(talos_leg, rng):
    j = talos_leg.joint_names
    n = len(j)
    A = rng.standard_normal((n + 6, n + 6))
    W = A @ A.T + (n + 6) * np.eye(n + 6)
    stack = TaskStack(talos_leg, weighting=W)
    stack.add(JointTask(talos_leg, j, name="joints"), MPTCLaw(100.0, 10.0))
    stack.add(PostureTask(talos_leg), MPTCLaw(np.arange(1.0, n + 1), 1.0), 0.1)
    for other in (fully_coupled(stack), fully_decoupled(stack), with_law(stack, "id")):
        assert isinstance(other.weighting_object, MatrixWeighting)
        assert np.array_equal(other.weighting, W)
    q, v = random_states(talos_leg, rng, 1)[0]
    res = Controller(fully_coupled(stack)).compute(q, v)
    assert np.array_equal(res.stacked()[2], W)


def test_user_weighting_must_be_spd_and_fit(talos_leg):
    with pytest.raises(GainError, match="positive definite"):
        TaskStack(talos_leg, weighting=-np.eye(6))
    with pytest.raises(GainError, match="symmetric"):
        TaskStack(talos_leg, weighting=np.triu(np.ones((6, 6))))
    stack = TaskStack(talos_leg, weighting=np.eye(5))
    stack.add(PostureTask(talos_leg), MPTCLaw(10.0, 1.0))
    talos_leg.update(talos_leg.q_reference, np.zeros(talos_leg.nv))
    with pytest.raises(GainError, match="6x6"):
        Controller(stack).compute(talos_leg.q_reference, np.zeros(talos_leg.nv))


def test_id_gain_matching_is_an_explicit_readable_step(talos_leg):
    from mptc import IDLaw

    stack = TaskStack(talos_leg)
    law = IDLaw(K=100.0, D=10.0)
    stack.add(PostureTask(talos_leg), law)
    assert law.needs_state and law.kp is None
    talos_leg.update(talos_leg.q_reference, np.zeros(talos_leg.nv))
    assert stack.prepare_laws() == ["posture"]
    assert law.matched and not law.needs_state
    Li = stack.evaluate_stacked(0.0).ts.Li
    np.testing.assert_allclose(law.kp, Li @ law.K, rtol=1e-12)
    assert stack.prepare_laws() == []  # done once
