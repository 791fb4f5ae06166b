"""What the solve stage keeps from one tick to the next follows every change: torque limits
assigned between ticks, contact rows whose number changes, problem fields reassigned; and
the fused feasibility checks decide as the per-block checks they replaced."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mptc import CartesianTask, Controller, MPTCLaw, PostureTask, TaskStack, robots
from mptc.contacts import SurfaceContact
from mptc.controller import QPController
from mptc.errors import ConfigurationError
from mptc.formulation import FEASIBILITY_TOL, Problem, violates
from mptc.solvers import Actuation, PinvSolver
from mptc.solvers.ladder import _interior
from test_qp import SOLE, _talos_stack
from test_qp import _talos_state as _state


@pytest.fixture(scope="module")
def talos():
    return robots.load("talos")


def _contacts(model, cls=SurfaceContact):
    return [cls(model, f"{s}_sole_link", *SOLE, name=f"{s}_sole") for s in ("left", "right")]


def test_torque_limits_assigned_between_ticks_bound_the_next_qp(talos, rng):
    """The QP's torque bounds are derived once per limit set: new limits assigned between
    ticks bound the very next tick, as a solver built with them does."""
    lim = talos.effort_limit.copy()
    small = 0.2 * lim
    states = [_state(talos, rng) for _ in range(3)]
    changed = QPController(_talos_stack(talos), _contacts(talos))
    fresh = QPController(_talos_stack(talos), _contacts(talos), torque_limits=small)
    changed.compute(*states[0], 0.0)
    fresh.compute(*states[0], 0.0)
    changed.qp.tau_max = small
    at_limit = 0
    for i, (q, v) in enumerate(states[1:], 1):
        a, b = changed.compute(q, v, 1e-3 * i), fresh.compute(q, v, 1e-3 * i)
        assert a.status == b.status == "ok"
        assert (np.abs(a.tau_j) <= small * (1 + 1e-12)).all()
        np.testing.assert_allclose(a.tau, b.tau, rtol=0, atol=1e-8 * np.abs(b.tau).max())
        at_limit += int((np.abs(a.tau_j) > small * (1 - 1e-9)).sum())
    assert at_limit > 0  # the new limits bind: the test sees them


def test_torque_limits_assigned_to_the_pseudo_inverse_solver(rng):
    model = robots.load("panda")
    s = TaskStack(model)
    s.add(
        CartesianTask(model, "panda_hand", name="hand"),
        MPTCLaw([800] * 3 + [50] * 3, [80] * 3 + [5] * 3),
    )
    s.add(PostureTask(model), MPTCLaw(10, 1), 0.1)
    small = 0.05 * model.effort_limit
    changed, fresh = Controller(s), Controller(s, PinvSolver(model, torque_limits=small))
    q0 = model.q_reference + 0.5 * rng.standard_normal(model.nq)
    v0 = 2 * rng.standard_normal(model.nv)
    changed.compute(q0, v0, 0.0)
    changed.solver.tau_max = small
    a, b = changed.compute(q0, v0, 0.001), fresh.compute(q0, v0, 0.001)
    assert (np.abs(a.tau) <= small * (1 + 1e-12)).all()
    assert (np.abs(a.tau) > small * (1 - 1e-9)).any()  # binding
    np.testing.assert_allclose(a.tau, b.tau, rtol=0, atol=1e-8 * np.abs(b.tau).max())


def test_torque_limits_are_assigned_not_edited_in_place(talos):
    qp = QPController(_talos_stack(talos), _contacts(talos)).qp
    with pytest.raises(ValueError):
        qp.tau_max[0] = 1.0  # would bypass the bounds derived from it: read-only
    for bad in (np.zeros(talos.n_act), np.ones(3), np.full(talos.n_act, np.nan), "big", None):
        with pytest.raises(ConfigurationError, match="positive"):
            qp.tau_max = bad
    mine = np.full(talos.n_act, 50.0)
    qp.tau_max = mine
    mine[:] = 1.0  # the solver keeps its own copy
    assert (qp.tau_max == 50.0).all()
    assert (qp.lb[: talos.n_act] == -50.0).all() and (qp.ub[: talos.n_act] == 50.0).all()


def test_contact_rows_whose_number_changes_between_ticks(talos, rng):
    """A contact whose constraint matrix changes shape (here: the centre-of-pressure rows
    dropped on odd ticks) gets new row buffers: every tick's solution is the one of a
    solver that never saw the other shape, and meets the rows of its own tick."""

    class Switching(SurfaceContact):
        odd = False

        def constraints(self, s):
            G, h = super().constraints(s)
            return (G[:6], h[:6]) if Switching.odd else (G, h)

    ctrl = QPController(_talos_stack(talos), _contacts(talos, Switching))
    full = 0
    for i in range(6):
        Switching.odd = bool(i % 2)
        q, v = _state(talos, rng)
        a = ctrl.compute(q, v, 1e-3 * i)
        b = QPController(_talos_stack(talos), _contacts(talos, Switching)).compute(q, v, 1e-3 * i)
        assert a.status == b.status == "ok"
        np.testing.assert_allclose(a.tau, b.tau, rtol=0, atol=1e-7 * np.abs(b.tau).max())
        rows = 6 if Switching.odd else 12
        assert ctrl.qp._G is not None and ctrl.qp._G.shape[0] == 2 * rows
        assert ctrl.qp._hi.shape[0] == ctrl.qp.n_u + 2 * rows
        for c, w in zip(ctrl.qp.contacts, a.wrenches, strict=True):
            G, h = c.constraints(1.0)
            assert (G @ w <= h + 1e-6).all()
        full += not Switching.odd
    assert full == 3


def _problem(n, m, rng, stacked):
    lb = -rng.uniform(0.1, 2.0, n)
    ub = rng.uniform(0.1, 2.0, n)
    A = rng.standard_normal((m, n)) if m else None
    lo = -rng.uniform(0.1, 2.0, m)
    hi = rng.uniform(0.1, 2.0, m)
    lo[rng.random(m) < 0.3] = -1e30  # one-sided rows, as the contact rows
    kw: dict = {}
    if stacked and m:
        lo_all, hi_all = np.concatenate((lb, lo)), np.concatenate((ub, hi))
        lb, lo, ub, hi = lo_all[:n], lo_all[n:], hi_all[:n], hi_all[n:]
        kw["stacked"] = (lo_all, hi_all)
    act = Actuation(0, n, np.zeros((0, n)))
    return Problem(np.eye(n), np.zeros(n), lb, ub, act, None, A, lo if m else None,
                   hi if m else None, **kw)  # fmt: skip


def _violates_per_block(p, u, tol):
    """The check before the fused one (0.2.x): four reductions."""
    if (u < p.lb - tol).any() or (u > p.ub + tol).any():
        return True
    if p.A is not None:
        r = p.A.dot(u)
        return bool((r > p.upper + tol).any() or (r < p.lower - tol).any())
    return False


def _interior_per_block(p, u, tol):
    if (u <= p.lb + tol).any() or (u >= p.ub - tol).any():
        return False
    if p.A is not None:
        r = p.A.dot(u)
        return bool((r < p.upper - tol).all() and (r > p.lower + tol).all())
    return True


@settings(max_examples=300, deadline=None)
@given(
    n=st.integers(1, 6),
    m=st.integers(0, 4),
    seed=st.integers(0, 2**32 - 1),
    tol=st.sampled_from([0.0, FEASIBILITY_TOL, 1e-3]),
    stacked=st.booleans(),
)
def test_fused_checks_decide_as_the_per_block_checks(n, m, seed, tol, stacked):
    """violates and the interior hint of [u; A u] at once: the same answer as one check per
    bound and row block, also for u exactly on a bound or a tolerance away from it."""
    rng = np.random.default_rng(seed)
    p = _problem(n, m, rng, stacked)
    for _ in range(5):
        u = rng.uniform(-2.5, 2.5, n)
        pick = rng.integers(0, 5, n)  # some entries exactly at a bound +- tol
        u = np.where(pick == 1, p.lb, u)
        u = np.where(pick == 2, p.ub, u)
        u = np.where(pick == 3, p.lb - tol, u)
        u = np.where(pick == 4, p.ub + tol, u)
        assert violates(p, u, tol) == _violates_per_block(p, u, tol)
        assert _interior(p, u, tol) == _interior_per_block(p, u, tol)


def test_stacked_bounds_follow_the_problem_fields(rng):
    """``Problem.stacked`` is used only while lb, lower, ub, upper are its views: a field
    reassigned after the build is seen (no stale buffer), an edit in place is seen too."""
    p = _problem(3, 2, rng, stacked=True)
    assert p.stacked is not None
    lo, hi = p.bounds_of_rows()
    assert lo is p.stacked[0] and hi is p.stacked[1]
    p.upper[0] = 7.0  # in place: a view of the buffer
    assert p.bounds_of_rows()[1][3] == 7.0
    p.upper = np.array([-5.0, -5.0])  # reassigned: the buffer no longer holds it
    lo, hi = p.bounds_of_rows()
    assert hi is not p.stacked[1] and (hi[3:] == -5.0).all() and (hi[:3] == p.ub).all()
    u = np.zeros(3)
    assert violates(p, u) == _violates_per_block(p, u, FEASIBILITY_TOL)
