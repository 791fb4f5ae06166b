"""Footstep plans on flat ground: straight, curved (turning) and sideways walks.

A plan is a list of :class:`Footstep` (foothold position [m] and yaw [rad] about the
world z axis, sole frame convention: x forward, y left, z up). The list holds the two
*initial* feet first, then one entry per step, so that step ``j`` (``j = 0, 1, ...``)
moves the foot ``footsteps[j]`` to ``footsteps[j + 2]`` while ``footsteps[j + 1]`` is the
stance foot. Sides therefore alternate along the list. This is the layout
:class:`mptc.walking.schedule.WalkSchedule` expects.

Geometry (used by :func:`plan_footsteps`): a *path frame* P = (x, y, theta) runs along the
walk between the feet; each foot sits at ``P (+) (0, +-step_width/2)`` with yaw ``theta``
(the leading foot of a sideways walk a further ``lateral`` outwards), so the feet keep
``step_width`` between them measured in the local (path) frame, also while turning.
Every step advances the path frame by a chord of a circular arc: rotate by half the
per-step yaw, translate by ``(step_length, lateral)`` in that frame, rotate by the
other half. For a constant per-step yaw ``dtheta`` the path-frame origins then lie exactly
on a circle of radius ``step_length / (2 sin(dtheta / 2))`` (the walking path's centre
line), and the feet on the two concentric circles ``+- step_width / 2`` from it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import pinocchio as pin

from mptc.errors import ConfigurationError
from mptc.reals import (
    FINITE,
    LATERAL_STEP,
    STEP_LENGTH,
    STEP_WIDTH,
    Real,
)

Side = Literal["left", "right"]
SIDES: tuple[str, str] = ("left", "right")

#: Largest per-step yaw accepted by :func:`plan_footsteps` [rad] (45 deg).
MAX_YAW_PER_STEP = math.pi / 4
# the ranges of step_length, step_width and lateral are shared with the scenario schema
# (mptc.reals: MAX_STEP_LENGTH, MAX_LATERAL, STEP_LENGTH, STEP_WIDTH, LATERAL_STEP)


# ---------------------------------------------------------------------------- checks
def _fail(context: str, name: str, value: object, expected: str) -> ConfigurationError:
    return ConfigurationError(
        f"{context}: parameter {name!r} = {value!r} is invalid; expected {expected}"
    )


def _check_in(context: str, name: str, value: object, within: Real = FINITE) -> float:
    """``value`` as a float within the range ``within`` (:mod:`mptc.reals`), else a
    ConfigurationError naming the parameter and the range."""
    try:
        out = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise _fail(context, name, value, "a real number") from None
    if not within.contains(out):
        raise _fail(context, name, value, within.describe())
    return out


def _check_real(context: str, name: str, value: object) -> float:
    return _check_in(context, name, value)


def _check_positive(context: str, name: str, value: object, unit: str) -> float:
    return _check_in(context, name, value, Real(gt=0.0, unit=unit))


def _check_side(context: str, name: str, value: object) -> Side:
    if value == "left" or value == "right":
        return value
    raise _fail(context, name, value, "'left' or 'right'")


def other_side(side: str) -> Side:
    """The opposite foot: ``"left"`` <-> ``"right"``."""
    return "right" if side == "left" else "left"


def wrap_angle(angle: float) -> float:
    """Wrap an angle [rad] to (-pi, pi]."""
    a = math.remainder(float(angle), 2.0 * math.pi)
    return math.pi if a == -math.pi else a


def rot_z(yaw: float) -> np.ndarray:
    """Rotation matrix (3x3) about the world z axis by ``yaw`` [rad]."""
    return pin.rpy.rpyToMatrix(0.0, 0.0, float(yaw))


# ---------------------------------------------------------------------------- Footstep
@dataclass(frozen=True)
class Footstep:
    """One foothold: which foot, where its sole frame is and its yaw.

    Attributes:
        side: ``"left"`` or ``"right"``.
        position: sole-frame origin in the world frame, shape (3,) [m] (read-only copy).
        yaw: rotation of the sole about the world z axis [rad] (the sole is flat).
    """

    side: Side
    position: np.ndarray = field(repr=True)
    yaw: float = 0.0

    def __post_init__(self) -> None:
        _check_side("Footstep", "side", self.side)
        try:
            p = np.array(self.position, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise _fail("Footstep", "position", self.position, "a 3-vector [m]") from None
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise _fail("Footstep", "position", self.position, "a finite 3-vector [m]")
        p.setflags(write=False)
        object.__setattr__(self, "position", p)
        object.__setattr__(self, "yaw", _check_real("Footstep", "yaw", self.yaw))

    @property
    def rotation(self) -> np.ndarray:
        """Sole orientation R = Rz(yaw), 3x3."""
        return rot_z(self.yaw)

    def homogeneous(self) -> np.ndarray:
        """Sole pose as a 4x4 homogeneous transform (world <- sole)."""
        T = np.eye(4)
        T[:3, :3] = self.rotation
        T[:3, 3] = self.position
        return T

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Footstep):
            return NotImplemented
        return (
            self.side == other.side
            and self.yaw == other.yaw
            and bool(np.array_equal(self.position, other.position))
        )

    def __hash__(self) -> int:
        return hash((self.side, self.yaw, tuple(self.position.tolist())))


# ---------------------------------------------------------------------------- planner
def _pose3(context: str, name: str, value: object) -> tuple[float, float, float]:
    try:
        seq: tuple[object, ...] = tuple(value)  # type: ignore[arg-type]
    except TypeError:
        raise _fail(context, name, value, "a tuple (x [m], y [m], yaw [rad])") from None
    if len(seq) != 3:
        raise _fail(context, name, value, "a tuple (x [m], y [m], yaw [rad])")
    x, y, yaw = (_check_real(context, f"{name}[{i}]", v) for i, v in enumerate(seq))
    return x, y, yaw


def _foot_at(side: Side, frame: tuple[float, float, float], offset: float) -> Footstep:
    """Foot ``side`` at lateral ``offset`` [m] (local y) from the path frame (x, y, theta)."""
    x, y, th = frame
    return Footstep(
        side,
        np.array([x - math.sin(th) * offset, y + math.cos(th) * offset, 0.0]),
        wrap_angle(th),
    )


def plan_footsteps(
    n_steps: int,
    step_length: float,
    step_width: float,
    turn: float = 0.0,
    lateral: float = 0.0,
    start_left: Sequence[float] | None = None,
    start_right: Sequence[float] | None = None,
    first_side: Side | None = None,
) -> list[Footstep]:
    """Plan a straight, curved or sideways walk on flat ground (z = 0), ending feet together.

    Every step ``j = 1 .. n_steps`` advances the path frame by ``(step_length, lateral)`` and
    rotates it by ``turn / n_steps`` (a chord of a circular arc, see the module doc) and
    places the stepping foot at ``+- step_width / 2`` from it in the local frame; a foot on
    the side of lateral motion lands a further ``lateral`` outwards, so during sideways
    walking the stance alternates between ``step_width + 2 |lateral|`` (after the leading
    foot) and ``step_width`` (after the trailing foot) and never gets narrower.

    Args:
        n_steps: number of walking steps (>= 1). One *closing step* is appended that puts
            the other foot beside the last one (``step_width`` apart in the last foot's
            frame, same yaw), so the walk has ``n_steps + 1`` steps and the returned list
            ``n_steps + 3`` entries. (In pure sideways walking with even ``n_steps`` the
            feet are already together and the closing step is a step in place.)
        step_length: forward advance of the path frame per step [m] along the walking
            direction (negative: backwards), ``|step_length| < 1``. The first step moves
            its foot by ``step_length`` from the feet-together stance, later steps by about
            ``2 step_length`` (half first and last strides).
        step_width: lateral distance between the feet in the local (path) frame [m],
            ``0 < step_width < 1``; kept while turning.
        turn: *total* yaw change of the walk [rad] (positive: counter-clockwise, to the
            left), spread evenly over the ``n_steps`` walking steps: the per-step yaw is
            ``turn / n_steps``, at most pi/4 in magnitude. The closing step does not rotate.
            With ``step_length != 0`` the path is a circular arc of radius
            ``step_length / (2 sin(turn / (2 n_steps)))``; with ``step_length = 0`` the robot
            turns in place about the path frame.
        lateral: sideways advance of the path frame per step [m] (positive: to the left),
            ``|lateral| < 0.5``. The foot on the side of motion must go first (it leads).
            The closing step moves the feet centre one more ``lateral`` when ``n_steps`` is
            odd (it is the trailing foot catching up).
        start_left: initial left-foot pose (x [m], y [m], yaw [rad]); default
            ``(0, +step_width/2, 0)``.
        start_right: initial right-foot pose (x [m], y [m], yaw [rad]); default
            ``(0, -step_width/2, 0)``. The initial path frame is the midpoint of the two
            start feet with their mean yaw.
        first_side: the foot that swings first, ``"left"`` or ``"right"``. Default (None):
            the side of lateral motion if ``lateral != 0``, else the inner side of the turn
            (``"left"`` for ``turn > 0``: an opening step), else ``"right"``.

    Returns:
        ``[first-swing foot at start, first stance foot at start, step 1, ..., step n_steps,
        closing step]``; step ``j`` (0-based) moves ``footsteps[j]`` to ``footsteps[j + 2]``.

    Raises:
        ConfigurationError: a parameter out of range or inconsistent (the message names it,
            its value and what is accepted).
    """
    ctx = "plan_footsteps"
    if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)) or n_steps < 1:
        raise _fail(ctx, "n_steps", n_steps, "an integer >= 1")
    n = int(n_steps)
    length = _check_in(ctx, "step_length", step_length, STEP_LENGTH)
    width = _check_in(ctx, "step_width", step_width, STEP_WIDTH)
    turn_f = _check_real(ctx, "turn", turn)
    dtheta = turn_f / n
    if abs(dtheta) > MAX_YAW_PER_STEP + 1e-12:
        raise _fail(
            ctx,
            "turn",
            turn,
            f"|turn| / n_steps <= pi/4 rad per step (|turn| <= {n * MAX_YAW_PER_STEP:.4f} "
            f"rad for n_steps={n}); got {dtheta:.4f} rad per step",
        )
    lat = _check_in(ctx, "lateral", lateral, LATERAL_STEP)
    leading: Side | None = "left" if lat > 0 else "right" if lat < 0 else None
    if first_side is None:
        first: Side = leading or ("left" if turn_f > 0 else "right")
    else:
        first = _check_side(ctx, "first_side", first_side)
        if leading is not None and first != leading:
            raise _fail(
                ctx,
                "first_side",
                first_side,
                f"{leading!r} for lateral = {lat} m (the foot on the side of motion leads; "
                f"otherwise the first step would narrow the stance)",
            )

    left = (
        _pose3(ctx, "start_left", start_left) if start_left is not None else (0.0, 0.5 * width, 0.0)
    )
    right = (
        _pose3(ctx, "start_right", start_right)
        if start_right is not None
        else (0.0, -0.5 * width, 0.0)
    )
    th0 = math.atan2(math.sin(left[2]) + math.sin(right[2]), math.cos(left[2]) + math.cos(right[2]))
    frame = (0.5 * (left[0] + right[0]), 0.5 * (left[1] + right[1]), th0)

    start = {
        "left": Footstep("left", np.array([left[0], left[1], 0.0]), left[2]),
        "right": Footstep("right", np.array([right[0], right[1], 0.0]), right[2]),
    }
    steps = [start[first], start[other_side(first)]]
    side: Side = first
    for _ in range(n):
        x, y, th = frame
        mid = th + 0.5 * dtheta
        frame = (
            x + math.cos(mid) * length - math.sin(mid) * lat,
            y + math.sin(mid) * length + math.cos(mid) * lat,
            th + dtheta,
        )
        offset = 0.5 * width if side == "left" else -0.5 * width
        if side == leading:
            offset += lat
        steps.append(_foot_at(side, frame, offset))
        side = other_side(side)
    # closing step: beside the last foot, step_width apart in its frame, same yaw
    last = steps[-1]
    frame = (float(last.position[0]), float(last.position[1]), last.yaw)
    steps.append(_foot_at(side, frame, width if side == "left" else -width))
    return steps
