"""talos-walk-experiment (issue 13 item 5): the paper's TORO walking experiment (Sec. V-B,
Fig. 5) walks its six steps against a plant with torque offsets and joint friction."""

from __future__ import annotations

import pytest

from mptc.run import run
from mptc.scenarios import loader


def test_setup_is_the_papers():
    sc, f = loader.load("talos-walk-experiment")
    w = sc.walking
    assert w is not None
    assert (w.steps, w.step_length, w.t_ss, w.t_ds) == (6, 0.15, 0.9, 0.3)
    laws = {t.name: t.law for t in sc.tasks}
    # separate MPTC tasks for the feet, torso, legs, waist, upper body; DCM and angular
    # momentum as the paper's additional controllers
    assert {k for k, v in laws.items() if v == "mptc"} == {
        "left_foot", "right_foot", "torso", "posture_legs", "posture_waist", "posture_upper"
    }  # fmt: skip
    assert {t.type for t in sc.tasks} >= {"dcm", "angular_momentum", "foot", "cartesian"}
    plant = sc.simulator.plant
    assert isinstance(plant.torque_offset, dict) and plant.torque_offset
    assert isinstance(plant.coulomb_friction, dict) and plant.coulomb_friction


@pytest.fixture(scope="module")
def walked():
    return run("talos-walk-experiment", progress=False, plots=False)


def test_walks_its_steps_against_offsets_and_friction(walked):
    m = walked.metrics
    assert m["fell"] is False
    assert m["steps_planned"] == 7  # six steps and the closing step
    assert m["steps_completed"] == 7
    assert m["qp_failures"] == 0
    assert 0.8 < m["distance_m"] < 1.05
    # the plant errors do show as tracking errors (nominal plant: < 1 mm feet, < 4 mm DCM)
    assert m["max_foot_position_error_m"] > 0.003
    assert m["max_dcm_error_m"] > 0.01
