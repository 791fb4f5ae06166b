"""Walking patterns: footstep plans, contact schedules, DCM/CoM references and swing feet.

Typical use (Talos-like defaults)::

    from mptc.walking import plan_footsteps, WalkSchedule, DCMPlan

    steps = plan_footsteps(n_steps=6, step_length=0.2, step_width=0.17)  # feet at y = +-0.085 m
    schedule = WalkSchedule(steps, t_ss=0.8, t_ds=0.12, t_init=1.0, t_final=1.0)
    plan = DCMPlan(schedule, z0=0.87)
    c, c_dot, c_ddot = plan.com(t)            # CoM reference
    swing = schedule.swing(t)                 # None in double support
    traj = schedule.swing_trajectory(step=0, apex_height=0.05)
    p, pd, pdd = traj.position(t)

Modules: :mod:`~mptc.walking.footsteps` (Footstep, plan_footsteps),
:mod:`~mptc.walking.schedule` (WalkSchedule: phases, supports, contact events and ramps),
:mod:`~mptc.walking.dcm` (DCMPlan after Englsberger et al., IEEE T-RO 2015),
:mod:`~mptc.walking.swing` (SwingTrajectory),
:mod:`~mptc.walking.walk` (Walk: all of it planned from a robot's initial pose, with the
contact activations of both soles).
"""

from mptc.walking.dcm import GRAVITY, DCMPlan, DCMSamples
from mptc.walking.footsteps import Footstep, Side, other_side, plan_footsteps, rot_z, wrap_angle
from mptc.walking.schedule import ContactEvent, Phase, RampWindow, SwingPhase, WalkSchedule
from mptc.walking.swing import SwingTrajectory
from mptc.walking.walk import Walk

__all__ = [
    "Footstep",
    "Side",
    "plan_footsteps",
    "other_side",
    "rot_z",
    "wrap_angle",
    "WalkSchedule",
    "Phase",
    "SwingPhase",
    "ContactEvent",
    "RampWindow",
    "DCMPlan",
    "DCMSamples",
    "GRAVITY",
    "SwingTrajectory",
    "Walk",
]
