"""A whole walk planned from a robot's initial pose: footsteps, schedule, DCM plan and the
references of both feet, and the contact activations that follow the schedule.

Pure planning: nothing here touches contacts, tasks or a controller; consumers read the plan
(tasks follow :attr:`Walk.foot_position` / :attr:`Walk.plan`, contacts take
:meth:`Walk.contact_activation` through ``Contact.follow``).
"""

from __future__ import annotations

import numpy as np

from mptc.contacts import PiecewiseLinear
from mptc.errors import ConfigurationError
from mptc.model import RobotModel
from mptc.walking.dcm import DCMPlan
from mptc.walking.footsteps import Side, plan_footsteps
from mptc.walking.references import FootOrientationReference, FootPositionReference
from mptc.walking.schedule import WalkSchedule

SIDES: tuple[Side, Side] = ("left", "right")


class Walk:
    """A walking plan: ``schedule`` (footsteps and phases), ``plan`` (DCM / CoM references),
    ``frames`` (side -> sole frame name), per side ``foot_position`` [m] and
    ``foot_orientation`` references, ``apex_height`` [m] of the swings and ``contact_ramp``
    [s], the duration of the contact release / activation ramps."""

    def __init__(
        self,
        schedule: WalkSchedule,
        plan: DCMPlan,
        frames: dict[str, str],
        apex_height: float = 0.05,
        contact_ramp: float = 0.04,
    ) -> None:
        self.schedule, self.plan, self.frames = schedule, plan, dict(frames)
        self.apex_height, self.contact_ramp = float(apex_height), float(contact_ramp)
        a = self.apex_height
        self.foot_position = {s: FootPositionReference(schedule, s, a) for s in SIDES}
        self.foot_orientation = {s: FootOrientationReference(schedule, s, a) for s in SIDES}

    @classmethod
    def from_robot(
        cls,
        model: RobotModel,
        q0: np.ndarray,
        *,
        steps: int,
        step_length: float = 0.15,
        step_width: float | None = None,
        turn: float = 0.0,
        lateral: float = 0.0,
        first_side: Side | None = None,
        t_ss: float = 0.8,
        t_ds: float = 0.12,
        t_init: float = 0.5,
        t_final: float = 1.0,
        apex_height: float = 0.05,
        z0: float | None = None,
        contact_ramp: float = 0.04,
        left_foot: str = "left_sole_link",
        right_foot: str = "right_sole_link",
    ) -> Walk:
        """Plan a walk starting from the soles' poses at ``q0`` (the keywords are the
        ``walking`` section of a scenario file, same units and defaults: lengths [m], angles
        [rad], times [s]). ``step_width`` defaults to the initial horizontal distance of the
        soles, ``z0`` (CoM height above the soles) to the initial one.

        Raises UnknownFrameError for an unknown sole frame, ConfigurationError for a
        parameter the planners reject."""
        frames = {"left": left_foot, "right": right_foot}
        poses = {s: model.placement_at(model.frame_id(f), q0) for s, f in frames.items()}

        def start(side: str) -> tuple[float, float, float]:
            p, R = poses[side].translation, poses[side].rotation
            return float(p[0]), float(p[1]), float(np.arctan2(R[1, 0], R[0, 0]))

        width = step_width or float(
            np.linalg.norm(poses["left"].translation[:2] - poses["right"].translation[:2])
        )
        footsteps = plan_footsteps(
            steps, step_length, width, turn, lateral, start("left"), start("right"), first_side
        )
        schedule = WalkSchedule(footsteps, t_ss, t_ds, t_init, t_final)
        com0 = model.com_at(q0)
        sole_z = 0.5 * (poses["left"].translation[2] + poses["right"].translation[2])
        height = z0 or float(com0[2] - sole_z)
        plan = DCMPlan(schedule, height, com_init=com0)
        return cls(schedule, plan, frames, apex_height, contact_ramp)

    def contact_activation(self, ramp: float | None = None) -> dict[str, PiecewiseLinear]:
        """Activation s(t) of each sole's contact (sole frame name -> schedule), with
        release / activation ramps of ``ramp`` [s] (default :attr:`contact_ramp`) as
        ``WalkSchedule.ramp_windows``: 1 on the ground, 0 in the air, linear in a ramp.

        The activation is piecewise linear, so it is tabulated once (knots straight from the
        ramp windows, with exact values: evaluating the ramp formula at a window's start
        gives 1 - 1e-16, and an activation below 1 caps f_z at s f_ramp instead of f_max)
        and read with an interpolation each tick. Hand one to a contact with
        ``contact.follow(schedule)``. Raises ConfigurationError when the ramps of one foot
        overlap or ``ramp`` is too long for the schedule."""
        r = self.contact_ramp if ramp is None else ramp
        windows = self.schedule.ramp_windows(r)
        out: dict[str, PiecewiseLinear] = {}
        for side, frame in self.frames.items():
            knots, vals = [0.0], [1.0]  # both feet on the ground at the start
            for w in sorted((w for w in windows if w.side == side), key=lambda w: w.t_start):
                for x, val in ((w.t_start, 1.0 - w.target), (w.t_end, w.target)):
                    if x > knots[-1]:
                        knots.append(x)
                        vals.append(val)
                    elif val != vals[-1]:
                        raise ConfigurationError(
                            f"contact ramps of the {side} foot overlap at t = {x} s; "
                            "use a shorter walking.contact_ramp"
                        )
            if self.schedule.duration > knots[-1]:
                knots.append(self.schedule.duration)
                vals.append(vals[-1])
            out[frame] = PiecewiseLinear(knots, vals)
        return out
