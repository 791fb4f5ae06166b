"""Contact schedule of a walk: which feet are on the ground when, and how to ramp contacts.

Timeline for footsteps ``f_0 .. f_{N+1}`` (``N`` steps; step ``j`` moves ``f_j`` to
``f_{j+2}`` over the stance foot ``f_{j+1}``, see :mod:`mptc.walking.footsteps`)::

    | DS_0 (t_init) | SS_0 (t_ss) | DS_1 (t_ds) | SS_1 | ... | SS_{N-1} | DS_N (t_final) |
    0                                                                               duration

* ``DS_k`` (double support, ``k = 0 .. N``): both feet on the ground. ``DS_0`` lasts
  ``t_init``, ``DS_N`` lasts ``t_final``, the others ``t_ds``.
* ``SS_j`` (single support, ``j = 0 .. N-1``): foot ``f_j`` swings to ``f_{j+2}``; only the
  stance foot ``f_{j+1}`` is in contact. Lift-off at the start, touch-down at the end.

duration = t_init + N t_ss + (N - 1) t_ds + t_final [s]. Phases are half-open
``[t_start, t_end)``; times before 0 belong to ``DS_0`` (s = 0), times at or after
``duration`` to ``DS_N`` (s = 1).

Contact ramps (for a QP with contact activations, see :mod:`mptc.contacts`): a foot's
contact is released over ``[t_lift - ramp, t_lift]`` (end of the preceding double support)
and re-activated over ``[t_touch, t_touch + ramp]`` (start of the following one), so the
load moves between the feet without force jumps, as in TSID / mc_rtc walking controllers.
"""

from __future__ import annotations

import bisect
from collections.abc import Sequence
from typing import TYPE_CHECKING, Literal, NamedTuple

import numpy as np

from mptc.contacts import snap_activation
from mptc.walking.footsteps import Footstep, _check_positive, _check_real, _check_side, _fail

if TYPE_CHECKING:
    from mptc.walking.swing import SwingTrajectory

PhaseKind = Literal["double", "single"]


class Phase(NamedTuple):
    """Phase at a time: ``kind`` ("double" | "single"), ``k`` (index k of DS_k or j of SS_j),
    ``s`` in [0, 1] (normalised time within the phase)."""

    kind: PhaseKind
    k: int
    s: float


class SwingPhase(NamedTuple):
    """A foot in the air: ``side``, footstep it left (``start``), footstep it goes to
    (``target``), ``s`` in [0, 1] (normalised swing time)."""

    side: str
    start: Footstep
    target: Footstep
    s: float


class ContactEvent(NamedTuple):
    """A contact change: time ``t`` [s], foot ``side``, ``kind`` ("lift" | "touch")."""

    t: float
    side: str
    kind: Literal["lift", "touch"]


class RampWindow(NamedTuple):
    """A contact activation ramp: foot ``side`` goes linearly to activation ``target``
    (0: released, 1: active) over ``[t_start, t_end]`` [s]; ``kind`` is "release" or
    "activate". Use as ``contact.ramp_to(w.target, w.t_start, w.duration)``."""

    side: str
    t_start: float
    t_end: float
    target: float
    kind: Literal["release", "activate"]

    @property
    def duration(self) -> float:
        """Length of the ramp [s]."""
        return self.t_end - self.t_start


class WalkSchedule:
    """Contact schedule from a footstep list and phase durations.

    Args:
        footsteps: ``[f_0, f_1, f_2, ...]`` as returned by
            :func:`mptc.walking.footsteps.plan_footsteps`: the two initial feet, then one
            footstep per step, sides alternating (at least 3 entries).
        t_ss: single-support (swing) duration [s], > 0.
        t_ds: double-support duration between steps [s], > 0.
        t_init: initial double support before the first lift-off [s], > 0 (e.g. 1 s: time
            for the CoM to shift over the first stance foot).
        t_final: final double support after the last touch-down [s], > 0 (time to bring
            the CoM to rest between the feet).

    Raises:
        ConfigurationError: bad durations or a footstep list whose sides do not alternate.
    """

    def __init__(
        self,
        footsteps: Sequence[Footstep],
        t_ss: float,
        t_ds: float,
        t_init: float = 1.0,
        t_final: float = 1.0,
    ) -> None:
        ctx = "WalkSchedule"
        steps = list(footsteps)
        if len(steps) < 3:
            raise _fail(
                ctx,
                "footsteps",
                f"<{len(steps)} footsteps>",
                "at least 3 footsteps (two initial feet and one step)",
            )
        for i, f in enumerate(steps):
            if not isinstance(f, Footstep):
                raise _fail(ctx, f"footsteps[{i}]", f, "a mptc.walking.Footstep")
        if steps[0].side == steps[1].side:
            raise _fail(
                ctx,
                "footsteps[1].side",
                steps[1].side,
                f"the side opposite to footsteps[0].side = {steps[0].side!r}",
            )
        for i in range(2, len(steps)):
            if steps[i].side != steps[i - 2].side:
                raise _fail(
                    ctx,
                    f"footsteps[{i}].side",
                    steps[i].side,
                    f"{steps[i - 2].side!r} (sides must alternate: step {i - 2} moves the "
                    f"{steps[i - 2].side} foot)",
                )
        self.footsteps: tuple[Footstep, ...] = tuple(steps)
        self.t_ss = _check_positive(ctx, "t_ss", t_ss, "s")
        self.t_ds = _check_positive(ctx, "t_ds", t_ds, "s")
        self.t_init = _check_positive(ctx, "t_init", t_init, "s")
        self.t_final = _check_positive(ctx, "t_final", t_final, "s")
        self.n_steps: int = len(steps) - 2

        # phase table: (kind, index, t_start, t_end), in time order
        self._phases: list[tuple[PhaseKind, int, float, float]] = [("double", 0, 0.0, self.t_init)]
        t = self.t_init
        for j in range(self.n_steps):
            self._phases.append(("single", j, t, t + self.t_ss))
            t += self.t_ss
            d = self.t_final if j == self.n_steps - 1 else self.t_ds
            self._phases.append(("double", j + 1, t, t + d))
            t += d
        self._starts = [p[2] for p in self._phases]
        self._last_phase: tuple[float, Phase] | None = None
        self.duration: float = t
        # per side: the touch-down times of its steps (increasing) and its footstep indices,
        # so foothold() is a bisection
        self._touchdowns: dict[str, tuple[list[float], list[int]]] = {}
        for first in (0, 1):
            idx = list(range(first, len(steps), 2))
            touch = [self._phases[2 * i + 1][3] for i in idx if i + 2 < len(steps)]
            self._touchdowns[steps[first].side] = (touch, idx)
        """Total duration of the walk [s]."""

    # ------------------------------------------------------------------ phases
    @property
    def phases(self) -> list[tuple[PhaseKind, int, float, float]]:
        """All phases in time order as ``(kind, index, t_start [s], t_end [s])``."""
        return list(self._phases)

    def phase_boundaries(self) -> np.ndarray:
        """Times at which one phase ends and the next starts [s] (lift-offs and touch-downs)."""
        return np.array([p[3] for p in self._phases[:-1]])

    def _locate(self, t: float) -> int:
        i = bisect.bisect_right(self._starts, t) - 1
        return min(max(i, 0), len(self._phases) - 1)

    def phase(self, t: float) -> Phase:
        """Phase at time ``t`` [s]: ``(kind, index, s)`` with ``s`` in [0, 1]."""
        last = self._last_phase  # asked several times per control tick
        if last is not None and last[0] == t:
            return last[1]
        t = _check_real("WalkSchedule.phase", "t", t)
        if t >= self.duration:
            ph = Phase("double", self.n_steps, 1.0)
        else:
            kind, k, t0, t1 = self._phases[self._locate(t)]
            ph = Phase(kind, k, min(max((t - t0) / (t1 - t0), 0.0), 1.0))
        self._last_phase = (t, ph)
        return ph

    def phase_interval(self, kind: PhaseKind, index: int) -> tuple[float, float]:
        """``(t_start, t_end)`` [s] of ``DS_index`` (kind "double") or ``SS_index`` ("single")."""
        if kind not in ("double", "single"):
            raise _fail("WalkSchedule.phase_interval", "kind", kind, "'double' or 'single'")
        n = self.n_steps + 1 if kind == "double" else self.n_steps
        if not 0 <= index < n:
            raise _fail(
                "WalkSchedule.phase_interval", "index", index, f"an integer in [0, {n - 1}]"
            )
        return self._phases[2 * index + (1 if kind == "single" else 0)][2:]  # type: ignore[return-value]

    def step_times(self, step: int) -> tuple[float, float]:
        """``(t_lift, t_touch)`` [s] of step ``step`` (0-based)."""
        return self.phase_interval("single", step)

    def stance_side(self, step: int) -> str:
        """The support foot during step ``step``."""
        return self.footsteps[step + 1].side

    def swing_side(self, step: int) -> str:
        """The swinging foot during step ``step``."""
        return self.footsteps[step].side

    # ------------------------------------------------------------------ contacts
    def support(self, t: float) -> frozenset[str]:
        """Feet in contact at time ``t`` [s]: ``{"left", "right"}`` or the stance foot alone."""
        kind, k, _ = self.phase(t)
        if kind == "double":
            return frozenset(("left", "right"))
        return frozenset((self.stance_side(k),))

    def swing(self, t: float) -> SwingPhase | None:
        """Swinging foot at ``t`` [s] as ``(side, start, target, s)``; None in double support."""
        kind, j, s = self.phase(t)
        if kind == "double":
            return None
        return SwingPhase(self.footsteps[j].side, self.footsteps[j], self.footsteps[j + 2], s)

    def foothold(self, side: str, t: float) -> Footstep:
        """Footstep where foot ``side`` last touched down at or before ``t`` [s].

        While that foot swings this is its lift-off footstep (use :meth:`swing` or
        :meth:`swing_trajectory` for the moving foot).
        """
        side = _check_side("WalkSchedule.foothold", "side", side)
        t = _check_real("WalkSchedule.foothold", "t", t)
        touch, idx = self._touchdowns[side]
        return self.footsteps[idx[bisect.bisect_right(touch, t)]]

    def stance_foot_pose(self, side: str, t: float) -> tuple[np.ndarray, float]:
        """Pose of foot ``side`` on the ground at ``t`` [s]: ``(position [m] (3,), yaw [rad])``.

        During that foot's own swing the lift-off pose is returned.
        """
        f = self.foothold(side, t)
        return f.position.copy(), f.yaw

    def contact_events(self) -> list[ContactEvent]:
        """All lift-offs and touch-downs in time order."""
        out: list[ContactEvent] = []
        for j in range(self.n_steps):
            t_lift, t_touch = self.step_times(j)
            side = self.swing_side(j)
            out.append(ContactEvent(t_lift, side, "lift"))
            out.append(ContactEvent(t_touch, side, "touch"))
        return out

    def _check_ramp(self, ramp: float) -> float:
        ctx = "WalkSchedule.ramp_windows"
        r = _check_positive(ctx, "ramp", ramp, "s")
        limit = min(self.t_init, self.t_final, 0.5 * self.t_ds if self.n_steps > 1 else np.inf)
        if r > limit + 1e-12:
            raise _fail(
                ctx,
                "ramp",
                ramp,
                f"0 < ramp <= {limit:g} s (= min(t_init, t_final, t_ds / 2): a release "
                f"and an activation ramp must both fit in each double support)",
            )
        return r

    def ramp_windows(self, ramp: float = 0.05) -> list[RampWindow]:
        """Suggested contact activation ramps of duration ``ramp`` [s], in time order.

        Before each lift-off the swing foot's contact is released over
        ``[t_lift - ramp, t_lift]``; after each touch-down it is re-activated over
        ``[t_touch, t_touch + ramp]``. Needs ``ramp <= min(t_init, t_final, t_ds / 2)``.
        """
        r = self._check_ramp(ramp)
        out: list[RampWindow] = []
        for j in range(self.n_steps):
            t_lift, t_touch = self.step_times(j)
            side = self.swing_side(j)
            out.append(RampWindow(side, t_lift - r, t_lift, 0.0, "release"))
            out.append(RampWindow(side, t_touch, t_touch + r, 1.0, "activate"))
        return out

    def contact_activation(self, side: str, t: float, ramp: float = 0.05) -> float:
        """Activation in [0, 1] of foot ``side``'s contact at ``t`` [s], as :meth:`ramp_windows`.

        1 on the ground outside ramps, 0 in the air, linear inside a ramp window.
        """
        side = _check_side("WalkSchedule.contact_activation", "side", side)
        t = _check_real("WalkSchedule.contact_activation", "t", t)
        r = self._check_ramp(ramp)
        for j in range(self.n_steps):
            if self.swing_side(j) != side:
                continue
            t_lift, t_touch = self.step_times(j)
            if t_lift - r <= t < t_lift:
                return snap_activation((t_lift - t) / r)
            if t_lift <= t < t_touch:
                return 0.0
            if t_touch <= t < t_touch + r:
                return snap_activation((t - t_touch) / r)
        return 1.0

    # ------------------------------------------------------------------ swing trajectories
    def swing_trajectory(self, step: int, apex_height: float = 0.05) -> SwingTrajectory:
        """Swing-foot trajectory of step ``step`` (see :class:`mptc.walking.swing.SwingTrajectory`).

        Args:
            step: 0-based step index.
            apex_height: foot clearance at mid-swing above the higher foothold [m].
        """
        from mptc.walking.swing import SwingTrajectory

        if not 0 <= step < self.n_steps:
            raise _fail(
                "WalkSchedule.swing_trajectory",
                "step",
                step,
                f"an integer in [0, {self.n_steps - 1}]",
            )
        t_lift, _ = self.step_times(step)
        a, b = self.footsteps[step], self.footsteps[step + 2]
        return SwingTrajectory(a.position, a.yaw, b.position, b.yaw, t_lift, self.t_ss, apex_height)

    def __repr__(self) -> str:
        return (
            f"WalkSchedule(n_steps={self.n_steps}, t_ss={self.t_ss}, t_ds={self.t_ds}, "
            f"t_init={self.t_init}, t_final={self.t_final}, duration={self.duration:.3f})"
        )
