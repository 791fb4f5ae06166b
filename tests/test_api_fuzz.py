"""Seeded API fuzz of the control tick (issue 19): fixed-base (Talos leg, Panda; pseudo-
inverse) and floating-base (Talos with two soles, Go2 with four point feet; QP with its
recovery ladder on) robots, each on the compiled and the numpy backend, at states from the
reference to |v| = 1e300 and positions of 1e300. Every call must give finite torques or an
:class:`mptc.errors.MptcError`: 0 NaN torques, 0 untyped errors, and no call so slow that it
looks like a hang (more than :data:`HANG_RATIO` times the median tick).

Each call is timed; the suite prints the slowest call and the median (``pytest -s``). The
number of calls follows the hypothesis profile (tests/conftest.py): "ci" (the default, ~10 s)
and ``--hypothesis-profile long`` (20 times more, new seeds every run).

Found by the long profile and fixed: a floating-base tick took minutes in proxqp (the
ladder's rung 3): Talos on numpy, seed 3368568381, call #4000 (base y = 5.5e8 m, |v| ~ 2)
took 406 s; its QP had max |H| 1.3 and max |g| 3.7e11, inside
``mptc.solvers.ladder.PROXQP_SCALE_LIMIT``. proxqp now runs with both iteration counts capped
and is skipped when the unconstrained minimiser lies beyond ``PROXQP_REACH`` times every
finite bound (:func:`test_a_base_far_from_its_targets_skips_the_iterative_rung`).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from functools import cache

import numpy as np
import pinocchio as pin
import pytest

from mptc import CartesianTask, Controller, MPTCLaw, PostureTask, TaskStack, errors, kernel, robots
from mptc.contacts import PointContact, SurfaceContact
from mptc.controller import QPController
from mptc.tasks import CoMTask

try:
    from hypothesis import settings

    #: calls per (robot, backend): 3 x the profile's max_examples (ci 100, long 2000)
    CALLS = 3 * settings.default.max_examples
    LONG = settings._current_profile == "long"
except ImportError:  # pragma: no cover - hypothesis is a test extra
    CALLS, LONG = 50, False

pytestmark = pytest.mark.filterwarnings(
    "ignore:overflow encountered:RuntimeWarning", "ignore:invalid value encountered:RuntimeWarning"
)

#: a call slower than this many median ticks is a hang (a generous ratio, no absolute time:
#: the suite runs on slow and loaded machines; the ratio the tick must meet is 100)
HANG_RATIO = 1000.0
#: the ratio issue 19 asks for, reported (not asserted: one descheduled call on a loaded CI
#: machine must not fail the suite)
TARGET_RATIO = 100.0

BACKENDS = ["numpy"] + (["compiled"] if kernel.available() else [])
ROBOTS = ["talos_left_leg", "panda", "talos", "go2"]


@cache
def _model(name: str):
    return robots.load(name)


def _controller(name: str, backend: str):
    model = _model(name)
    stack = TaskStack(model)
    if name == "talos_left_leg":
        stack.add(CartesianTask(model, "left_sole_link", name="sole"), MPTCLaw(1000.0, 100.0))
    elif name == "panda":
        stack.add(CartesianTask(model, "panda_hand", name="hand"), MPTCLaw(800.0, 80.0))
    else:
        stack.add(CoMTask(model), MPTCLaw(3000.0, 300.0), 10.0)
    stack.add(PostureTask(model), MPTCLaw(20.0, 2.0), 0.1)
    if not model.floating_base:
        return Controller(stack, backend=backend)
    if name == "talos":
        contacts = [
            SurfaceContact(model, f"{s}_sole_link", 0.18, 0.11, name=s) for s in ("left", "right")
        ]
    else:
        feet = [f"{leg}_foot" for leg in ("FL", "FR", "RL", "RR")]
        contacts = [PointContact(model, f, name=f) for f in feet]
    return QPController(stack, contacts, tick_backend=backend)  # the recovery ladder on


def _state(model, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, str]:
    """(q, v, kind): near the reference, uniform in the joint limits, or extreme (huge
    velocities, huge positions, both), of every sign."""
    kind = rng.choice(["reference", "uniform", "fast", "far", "far and fast", "tiny"])
    q = pin.integrate(model.model, model.q_reference, 0.05 * rng.standard_normal(model.nv))
    v = rng.standard_normal(model.nv)
    if kind == "uniform":
        lo, hi = model.model.lowerPositionLimit, model.model.upperPositionLimit
        j = slice(7, None) if model.floating_base else slice(None)
        q[j] = lo[j] + (hi[j] - lo[j]) * rng.uniform(size=q[j].size)
    if kind in ("fast", "far and fast"):
        v = 10.0 ** rng.uniform(2, 300) * rng.uniform(-1, 1, model.nv)
    if kind in ("far", "far and fast"):
        idx = rng.choice(model.nq, size=rng.integers(1, 4), replace=False)
        q[idx] = 10.0 ** rng.uniform(2, 300) * rng.choice([-1.0, 1.0], idx.size)
    if kind == "tiny":
        v = 1e-300 * rng.standard_normal(model.nv)
    return q, v, str(kind)


@dataclass
class Outcomes:
    """What the calls of the fuzz gave."""

    times: list[float] = field(default_factory=list)
    cases: list[str] = field(default_factory=list)
    typed: dict[str, int] = field(default_factory=dict)
    untyped: list[str] = field(default_factory=list)
    nan: list[str] = field(default_factory=list)

    def call(self, ctrl, q: np.ndarray, v: np.ndarray, t: float, case: str) -> None:
        t0 = time.perf_counter()
        try:
            res = ctrl.compute(q, v, t)
        except errors.MptcError as exc:
            self.typed[type(exc).__name__] = self.typed.get(type(exc).__name__, 0) + 1
        except Exception as exc:  # noqa: BLE001 - what the fuzz is looking for
            self.untyped.append(f"{case}: {type(exc).__name__}: {str(exc)[:200]}")
        else:
            if not (np.isfinite(res.tau).all() and np.isfinite(res.tau_j).all()):
                self.nan.append(case)
        self.times.append(time.perf_counter() - t0)
        self.cases.append(case)


def _fuzz(name: str, backend: str, seed: int) -> Outcomes:
    model = _model(name)
    ctrl = _controller(name, backend)
    ctrl.compute(model.q_reference, np.zeros(model.nv), 0.0)  # warm-up: first-tick setup
    rng = np.random.default_rng(seed)
    out = Outcomes()
    for i in range(CALLS):
        q, v, kind = _state(model, rng)
        out.call(ctrl, q, v, float(rng.uniform(0, 10)), f"{name}/{backend} #{i} ({kind})")
    return out


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("name", ROBOTS)
def test_fuzzed_ticks_are_finite_or_typed_and_bounded_in_time(name, backend):
    seed = int.from_bytes(os.urandom(4), "little") if LONG else 19
    out = _fuzz(name, backend, seed)
    times = np.array(out.times)
    median, slowest = float(np.median(times)), int(np.argmax(times))
    ratio = times[slowest] / median
    print(
        f"\n{name}/{backend} (seed {seed}): {len(times)} calls, median {median * 1e3:.3g} ms, "
        f"slowest {times[slowest] * 1e3:.3g} ms ({ratio:.0f}x the median, target "
        f"<= {TARGET_RATIO:g}x): {out.cases[slowest]}; typed errors {out.typed or 'none'}"
    )
    assert not out.untyped, out.untyped[:5]
    assert not out.nan, out.nan[:5]
    assert ratio <= HANG_RATIO, f"{out.cases[slowest]} took {ratio:.0f} median ticks"


@pytest.mark.parametrize(
    ("name", "backend", "seed", "index"),
    [
        # the 406 s tick: Talos, base 5.5e8 m from its targets (|g| / |H| ~ 1e11)
        ("talos", "numpy", 3368568381, 4000),
        # 34 ms (250x the median): Go2, base 8e7 m away; within 1e3 x the wrenches' box (1e6),
        # far beyond 1e3 x its torque limits
        ("go2", BACKENDS[-1], 1234384271, 2949),
    ],
)
def test_a_base_far_from_its_targets_skips_the_iterative_rung(
    monkeypatch, name, backend, seed, index
) -> None:
    """Ticks of the long-profile fuzz, replayed: daqp finds them infeasible; proxqp is not
    tried (``_well_scaled``), the ladder holds / falls back to the safe command at once, with
    finite torques."""
    from mptc.solvers import ladder

    calls = []
    real = ladder.ProblemSolver._solve_proxqp

    def counted(self, p):
        calls.append("proxqp")
        return real(self, p)

    monkeypatch.setattr(ladder.ProblemSolver, "_solve_proxqp", counted)
    model = _model(name)
    ctrl = _controller(name, backend)
    ctrl.compute(model.q_reference, np.zeros(model.nv), 0.0)
    rng = np.random.default_rng(seed)  # the fuzz's seed: replay up to its call #index
    for _ in range(index):
        _state(model, rng), rng.uniform(0, 10)
    q, v, _ = _state(model, rng)
    assert np.abs(q).max() > 1e7  # the base far away
    res = ctrl.compute(q, v, float(rng.uniform(0, 10)))
    assert np.isfinite(res.tau).all()
    assert calls == []  # the iterative rung was skipped
    assert res.solution.status.startswith("failed") or res.solution.status == "ok"
