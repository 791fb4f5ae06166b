"""Shared fixtures and numerical helpers for the mptc test suite.

Robots are cheap to build (~10 ms), but the URDF parse is still cached per session;
every test gets its *own* :class:`mptc.RobotModel` (a model holds per-tick state in
``model.data`` / ``model.terms``, so sharing one between tests would couple them).

Tolerances used across the suite (double precision, eps ~ 2.2e-16):

* ``FD_RTOL = 1e-6``: central differences with step ``FD_STEP = 1e-6`` have truncation
  error ~ h^2 |f'''| ~ 1e-12 and round-off error ~ eps |f| / h ~ 1e-10 relative to the
  size of the quantities involved; 1e-6 leaves four orders of margin and still catches
  any wrong term (a missing or wrong term is O(1) relative).
* ``ID_RTOL = 1e-8``: algebraic identities (T_k J_k^T = I, J^T Psi E_T = 0 ...) are
  exact up to round-off amplified by the conditioning of M and M_k (cond ~ 1e3-1e5 on
  these robots), i.e. ~1e-11 relative; 1e-8 is a safe ceiling.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin
import pytest

from mptc import robots
from mptc.model import RobotModel
from mptc.video import select_offscreen_gl

# as the mptc command does at its start: EGL for MuJoCo's renderer on a machine without a
# display, before any test imports MuJoCo (import mptc itself sets no variable)
select_offscreen_gl()

# ----------------------------------------------------------------------------- hypothesis
# Profiles of the property-based suite (tests/test_properties.py): "ci" (default; the whole
# file in well under a minute on a 2-core machine, the same cases on every run) and "long"
# (>= 10,000 cases over the suite, new random cases on every run):
#     python -m pytest tests/test_properties.py --hypothesis-profile long
# Each test takes its share of a profile's max_examples (tests/test_properties.py).
try:
    from hypothesis import HealthCheck, settings

    _slow_ok = [HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much]
    settings.register_profile(
        "ci", max_examples=100, deadline=None, derandomize=True, suppress_health_check=_slow_ok
    )
    settings.register_profile(
        "long", max_examples=2000, deadline=None, suppress_health_check=_slow_ok
    )
    settings.load_profile("ci")  # pytest --hypothesis-profile NAME loads another one after this
except ImportError:  # pragma: no cover - hypothesis is a test extra
    pass

FD_STEP = 1e-6
FD_RTOL = 1e-6
ID_RTOL = 1e-8

FIXED_BASE_ROBOTS = ("talos_left_leg", "panda")


@pytest.fixture(scope="session")
def _robot_cache() -> dict[str, RobotModel]:
    return {}


def _fresh(cache: dict[str, RobotModel], name: str) -> RobotModel:
    """A new RobotModel (own pin.Data, own per-tick terms) sharing nothing mutable."""
    if name not in cache:
        cache[name] = robots.load(name)
    proto = cache[name]
    return RobotModel(
        proto.model.copy(),
        name=proto.name,
        floating_base=proto.floating_base,
        q_reference=proto.q_reference.copy(),
        source=proto.source,
    )


@pytest.fixture
def load_robot(_robot_cache) -> Callable[[str], RobotModel]:
    """Factory: ``load_robot("panda")`` gives a fresh RobotModel of a built-in robot."""
    return lambda name: _fresh(_robot_cache, name)


@pytest.fixture(params=FIXED_BASE_ROBOTS)
def robot(request, _robot_cache) -> RobotModel:
    """Each fixed-base test robot in turn (fresh per test)."""
    return _fresh(_robot_cache, request.param)


@pytest.fixture
def talos_leg(_robot_cache) -> RobotModel:
    return _fresh(_robot_cache, "talos_left_leg")


@pytest.fixture
def panda(_robot_cache) -> RobotModel:
    return _fresh(_robot_cache, "panda")


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator: every test sees the same random numbers on every run."""
    return np.random.default_rng(20240521)


def random_state(
    model: RobotModel, rng: np.random.Generator, kind: str = "uniform", v_scale: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """A random state (q, v) of a fixed-base model.

    kind="uniform": q uniform within the joint limits (as ``pin.randomConfiguration``,
    drawn from ``rng`` so that it is reproducible); kind="near": q_reference plus
    0.2 rad noise, clipped to the limits. v ~ N(0, v_scale^2) [rad/s].
    """
    lo = np.asarray(model.model.lowerPositionLimit, float)
    hi = np.asarray(model.model.upperPositionLimit, float)
    if kind == "uniform":
        q = lo + (hi - lo) * rng.uniform(size=model.nq)
    elif kind == "near":
        q = np.clip(model.q_reference + 0.2 * rng.standard_normal(model.nq), lo, hi)
    else:  # pragma: no cover - test bug
        raise ValueError(kind)
    v = v_scale * rng.standard_normal(model.nv)
    return q, v


def random_states(
    model: RobotModel, rng: np.random.Generator, n: int = 4, v_scale: float = 1.0
) -> list[tuple[np.ndarray, np.ndarray]]:
    """n states alternating between uniform-in-limits and near-reference configurations."""
    return [
        random_state(model, rng, "uniform" if i % 2 == 0 else "near", v_scale) for i in range(n)
    ]


def central_difference(
    f: Callable[[np.ndarray], np.ndarray],
    model: RobotModel,
    q: np.ndarray,
    v: np.ndarray,
    h: float = FD_STEP,
) -> np.ndarray:
    """d/dt f(q(t)) at t=0 along q(t) = integrate(q, t v), by central differences."""
    qp = pin.integrate(model.model, q, h * v)
    qm = pin.integrate(model.model, q, -h * v)
    return (np.asarray(f(qp)) - np.asarray(f(qm))) / (2.0 * h)


def assert_rel_close(actual, expected, rtol: float, scale: float | None = None, what: str = ""):
    """max|actual - expected| <= rtol * scale; scale defaults to max(|expected|, |actual|).

    A norm-wise relative check: entries of very different size in one matrix (N vs Nm rows)
    are judged against the largest entry, as round-off is.
    """
    actual = np.asarray(actual, float)
    expected = np.asarray(expected, float)
    assert actual.shape == expected.shape, f"{what}: shape {actual.shape} != {expected.shape}"
    assert np.isfinite(actual).all(), f"{what}: non-finite entries"
    if scale is None:
        scale = max(np.abs(expected).max(initial=0.0), np.abs(actual).max(initial=0.0), 1e-300)
    err = np.abs(actual - expected).max(initial=0.0)
    assert err <= rtol * scale, f"{what}: max error {err:.3e} > {rtol:.1e} * scale {scale:.3e}"
