"""The schema and the constructors agree on the remaining real-number ranges (issue 21 item 9,
:mod:`mptc.reals`): for any value drawn, the scenario schema accepts it iff the constructor
does: a plant's ``mass_scale`` / ``inertia_scale`` (``RobotModel.scaled``), a DCM task's
``k_xi`` (``DCMTask``), a walk's ``step_length`` / ``step_width`` / ``lateral``
(``plan_footsteps``), a sine reference's ``ramp`` (``Sinusoid``), the scalar and diagonal
gains ``K`` / ``D`` (``MPTCLaw``) and ``id_gains`` (``IDLaw``). The joint-limit rows'
``dt``, ``margin`` and ``max_acceleration`` (no schema keys) take the shared ranges too."""

from __future__ import annotations

import math

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from pydantic import ValidationError  # noqa: E402

from mptc.errors import ConfigurationError, GainError, ModelError  # noqa: E402
from mptc.laws import IDLaw, MPTCLaw  # noqa: E402
from mptc.reals import MAX_LATERAL, MAX_STEP_LENGTH, MIN_DURATION  # noqa: E402
from mptc.references import Sinusoid  # noqa: E402
from mptc.scenarios import schema as S  # noqa: E402
from mptc.solvers.limits import JointLimits  # noqa: E402
from mptc.tasks.dcm import DCMTask  # noqa: E402
from mptc.walking.footsteps import plan_footsteps  # noqa: E402
from test_run_spec import _accepts, _panda  # noqa: E402

#: the edges of the ranges and what lies just beside them
EDGES = [0.0, -0.0, 1.0, -1.0, 0.5, -0.5, 1e-300, -1e-300, 5e-324, 1.0 - 2**-53, 0.5 - 2**-54]
reals = st.one_of(
    st.sampled_from(EDGES),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-2.0, max_value=2.0),
)
#: a non-finite scalar gain times the identity (the law then refuses it as non-finite)
pytestmark = pytest.mark.filterwarnings("ignore:invalid value encountered in multiply")


@settings(max_examples=60, deadline=None)
@given(key=st.sampled_from(["mass_scale", "inertia_scale"]), x=reals)
def test_mass_scale_schema_iff_scaled_model(key, x):
    schema = _accepts(lambda: S.PlantSpec.model_validate({key: x}))
    scaled = _accepts(lambda: _panda().scaled(**{key: x}))
    assert schema == scaled == (math.isfinite(x) and x > 0)


@given(k_xi=reals)
def test_dcm_gain_schema_iff_task(k_xi):
    task = {"name": "dcm", "type": "dcm", "law": "id", "K": 1.0, "D": 1.0, "k_xi": k_xi}
    schema = _accepts(lambda: S.DCMTaskSpec.model_validate(task))
    constructor = _accepts(lambda: DCMTask(_panda(), None, k_xi=k_xi))  # type: ignore[arg-type]
    assert schema == constructor == (math.isfinite(k_xi) and k_xi > 0)


@given(key=st.sampled_from(["step_length", "step_width", "lateral"]), x=reals)
def test_walk_geometry_schema_iff_planner(key, x):
    schema = _accepts(lambda: S.WalkingSpec.model_validate({"steps": 3, key: x}))
    keys = {"step_length": 0.15, "step_width": 0.2, key: x}
    planner = _accepts(lambda: plan_footsteps(3, **keys))
    assert schema == planner
    bound = MAX_LATERAL if key == "lateral" else MAX_STEP_LENGTH
    low = 0.0 if key == "step_width" else -bound
    assert planner == (math.isfinite(x) and low < x < bound)


@given(ramp=reals)
def test_sine_ramp_schema_iff_reference(ramp):
    ref = {"type": "sine", "amplitude": 0.1, "frequency": 1.0, "ramp": ramp}
    schema = _accepts(lambda: S.SineRef.model_validate(ref))
    reference = _accepts(lambda: Sinusoid([0.0], 0.1, 1.0, ramp=ramp))
    assert schema == reference == (ramp == 0 or (math.isfinite(ramp) and ramp >= MIN_DURATION))


def test_a_ramp_shorter_than_the_shortest_duration_is_refused_on_load():
    """``ramp: 1e-12`` passed the schema (ge=0) and failed when the reference was built."""
    ref = {"type": "sine", "amplitude": 0.1, "frequency": 1.0, "ramp": 1e-12}
    with pytest.raises(ValidationError, match=r"must be 0 or a finite number >= 1e-09 \[s\]"):
        S.SineRef.model_validate(ref)


gains = st.one_of(reals, st.lists(reals, min_size=2, max_size=2))


def _task(**keys) -> dict:
    return {"name": "t", "type": "joint", "joints": ["j1", "j2"], "K": 10.0, "D": 1.0, **keys}


def _bound(law) -> bool:
    return _accepts(lambda: law.bind(2, "t"))


@given(key=st.sampled_from(["K", "D"]), value=gains)
def test_scalar_and_diagonal_gains_schema_iff_law(key, value):
    schema = _accepts(lambda: S.JointTaskSpec.model_validate(_task(**{key: value})))
    law = _bound(MPTCLaw(**{"K": 10.0, "D": 1.0, key: value}))
    assert schema == law


@given(key=st.sampled_from(["kp", "kd"]), value=gains)
def test_id_gains_schema_iff_law(key, value):
    ids = {"kp": 100.0, "kd": 20.0, key: value}
    schema = _accepts(lambda: S.JointTaskSpec.model_validate(_task(law="id", id_gains=ids)))
    law = _bound(IDLaw(10.0, 1.0, **ids))
    assert schema == law


def test_gain_messages_name_the_range():
    with pytest.raises(
        GainError, match=r"'t': K \(stiffness\) must be positive definite: each entry .* > 0"
    ):
        MPTCLaw([1.0, -1.0], 1.0).bind(2, "t")
    with pytest.raises(ValidationError, match="kp\n.*must be a .*: each entry .*> 0, got 0.0"):
        S.JointTaskSpec.model_validate(_task(law="id", id_gains={"kp": 0.0, "kd": 1.0}))


@pytest.mark.parametrize(
    ("keys", "message"),
    [
        ({"dt": float("inf")}, r"joint limits: dt must be a finite number > 0 \[s\]"),
        ({"margin": -0.1}, r"margin must be a finite number >= 0 \[rad or m\]"),
        ({"max_acceleration": 0.0}, r"max_acceleration must be a finite number > 0"),
        ({"max_acceleration": "fast"}, r"max_acceleration must be .* got 'fast'"),
    ],
)
def test_joint_limits_take_the_shared_ranges(keys, message):
    with pytest.raises(ConfigurationError, match=message):
        JointLimits(_panda(), **{"dt": 1e-3, **keys})


def test_model_scale_error_is_a_model_error():
    with pytest.raises(ModelError, match=r"inertia_scale must be a finite number > 0, got nan"):
        _panda().scaled(1.0, float("nan"))
