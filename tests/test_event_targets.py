"""A reference change whose target the file leaves unset holds where the task is when the
event fires (issue 21: event references resolved unset targets to the reference posture, so
``reference: {type: constant, offset: [...]}`` at t = 2 s pulled the task back to the posture
plus the offset, wherever the robot was)."""

from __future__ import annotations

import numpy as np
import pytest

from mptc.references import Constant, MinimumJerk, Sinusoid
from mptc.run import run
from mptc.scenarios import loader
from mptc.sim.events import ReferenceChange

#: fixed-base-regulation with task B held 0.3 rad from the posture, and move_B (at 2 s)
#: giving it a new reference of its own
B_AWAY = "tasks.1.reference={type: constant, value: reference, offset: [0.3, -0.2, 0.1]}"
B_JOINTS = ["leg_left_4_joint", "leg_left_5_joint", "leg_left_6_joint"]


def _move_b(reference: str, sets: tuple[str, ...] = ()) -> tuple[ReferenceChange, object]:
    scenario, file = loader.load(
        "fixed-base-regulation", [B_AWAY, f"events.1.reference={reference}", *sets]
    )
    built = loader.build(scenario, file)
    (ev,) = [e for e in built.schedule.events if e.name == "move_B"]
    return ev, built


def _b_at(built, q: np.ndarray) -> np.ndarray:
    qi, _ = built.model.joint_indices(B_JOINTS)
    return q[qi]


@pytest.mark.parametrize(
    ("reference", "kind", "offset"),
    [
        ("{type: constant}", Constant, 0.0),
        ("{type: constant, offset: [0.05, 0, 0]}", Constant, 0.05),
        ("{type: sine, amplitude: 0.01, frequency: 1}", Sinusoid, 0.0),
        ("{type: min_jerk, goal: [0.1, 0, 0], goal_is_offset: true, t_start: 2, duration: 1}",
         MinimumJerk, 0.0),
    ],
)  # fmt: skip
def test_an_unset_target_is_the_state_when_the_event_fires(reference, kind, offset):
    ev, built = _move_b(reference)
    assert ev.at_state is not None
    q = built.q0.copy()
    qi, _ = built.model.joint_indices(B_JOINTS)
    q[qi] += [0.2, -0.1, 0.05]  # somewhere else than the start and the posture
    ref = ev.reference_at(q)
    assert isinstance(ref, kind)
    t = 0.0 if kind is not MinimumJerk else 2.0  # the move's start; a sine's offset at phase 0
    np.testing.assert_allclose(ref(t)[0], _b_at(built, q) + [offset, 0, 0], atol=1e-12)


@pytest.mark.parametrize("anchor", ["reference", "initial"])
def test_an_explicit_target_keeps_its_meaning(anchor):
    ev, built = _move_b(f"{{type: constant, value: {anchor}}}")
    assert ev.at_state is None
    q = built.q0 if anchor == "initial" else built.model.q_reference
    np.testing.assert_allclose(ev.reference_at(built.q0 * 0.0)(0.0)[0], _b_at(built, q), atol=1e-12)


def test_a_run_holds_task_b_where_the_event_finds_it():
    """With ``reference: {type: constant}`` at 2 s, B stays where it was held (0.3 rad from the
    posture); before, it was pulled back to the posture (0.3 rad away within 0.5 s)."""
    sets = [B_AWAY, "events.1.reference={type: constant}", "duration=2.6", "log_every=10"]
    scenario, file = loader.load("fixed-base-regulation", sets)
    built = loader.build(scenario, file)
    log = run("fixed-base-regulation", progress=False, plots=False, overrides=sets).log
    t, q = log["t"], log["q"]
    before, after = _b_at(built, q[np.searchsorted(t, 1.99)]), _b_at(built, q[-1])
    np.testing.assert_allclose(after, before, atol=0.02)
    posture = _b_at(built, built.model.q_reference)
    assert abs(before[0] - posture[0]) > 0.25  # B was away from the posture: the test tells
