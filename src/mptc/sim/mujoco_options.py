"""Options of :func:`mptc.sim.mujoco_build.build_mjmodel`, validated before any work: ground
contact parameters, scales, integrator, joint dynamics and sole boxes (ConfigurationError /
UnknownFrameError naming the option and the valid values)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from mptc.errors import ConfigurationError, UnknownFrameError
from mptc.extras import needs
from mptc.model import RobotModel
from mptc.reals import POSITIVE

with needs("sim"):
    import mujoco

#: Talos sole box: (length x [m], width y [m], thickness z [m], centre x [m], centre y [m])
#: in the sole frame; see the module docstring for where the numbers come from.
TALOS_SOLE_BOX: tuple[float, float, float, float, float] = (0.214, 0.134, 0.02, -0.0066, 0.0)

INTEGRATORS = {
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
}

# collision bits: the floor has contype 1; robot geoms that may touch the floor have
# conaffinity 1 and contype 0, so robot geoms never collide with each other.


def _positive(name: str, value: float) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ConfigurationError(
            f"build_mjmodel: {name} must be a positive number, got {value!r}"
        ) from None
    return POSITIVE.check(x, f"build_mjmodel: {name}")


def _link_frames(robot: RobotModel) -> list[str]:
    """Frames that can carry a sole: links and operational frames (not joint frames)."""
    skip = (pin.FrameType.JOINT, pin.FrameType.FIXED_JOINT)
    return [f.name for f in robot.model.frames if f.type not in skip and f.name != "universe"]


def _sole_box_tuple(frame: str, box) -> tuple[float, float, float, float, float]:
    try:
        vals = tuple(float(x) for x in box)
    except (TypeError, ValueError):
        vals = ()
    if len(vals) not in (3, 5):
        raise ConfigurationError(
            f"sole box of {frame!r} must be (length_x, width_y, thickness_z) or "
            f"(length_x, width_y, thickness_z, centre_x, centre_y) [m], got {box!r}"
        )
    for lbl, x in zip(("length_x", "width_y", "thickness_z"), vals[:3], strict=True):
        if not (math.isfinite(x) and x > 0):
            raise ConfigurationError(f"sole box of {frame!r}: {lbl} must be > 0 m, got {x}")
    if not all(math.isfinite(x) for x in vals):
        raise ConfigurationError(f"sole box of {frame!r}: entries must be finite, got {box!r}")
    lx, ly, lz = vals[:3]
    ox, oy = vals[3:] if len(vals) == 5 else (0.0, 0.0)
    return lx, ly, lz, ox, oy


def default_sole_boxes(robot: RobotModel) -> dict[str, tuple[float, ...]]:
    """Sole boxes used when ``sole_boxes`` is None: Talos's two feet, if present; else none."""
    names = set(robot.frame_names)
    if robot.floating_base and {"left_sole_link", "right_sole_link"} <= names:
        return {"left_sole_link": TALOS_SOLE_BOX, "right_sole_link": TALOS_SOLE_BOX}
    return {}


@dataclass(frozen=True)
class Ground:
    """Contact parameters of the floor and of the robot geoms that may touch it."""

    mu: float  # sliding friction
    solref: tuple[float, float]  # (timeconst [s], dampratio) or (-stiffness, -damping)
    solimp: tuple[float, ...]

    def apply(self, g: mujoco.MjsGeom) -> None:
        g.friction = np.array([self.mu, 0.005, 0.0001])
        g.solref = np.array(self.solref)
        g.solimp = np.array(self.solimp)


@dataclass(frozen=True)
class BuildOptions:
    """The validated options of :func:`build_mjmodel`."""

    floor: bool
    ground: Ground
    mass_scale: float
    inertia_scale: float
    timestep: float
    integrator: str
    cone: str
    joint_damping: float
    joint_frictionloss: float
    joint_armature: float


def validate_options(
    robot: RobotModel,
    floor: bool | None,
    friction: float,
    ground_solref: tuple[float, float] | None,
    ground_stiffness: float | None,
    ground_damping: float | None,
    ground_solimp: tuple[float, ...],
    mass_scale: float,
    inertia_scale: float | None,
    timestep: float,
    integrator: str,
    cone: str,
    joint_damping: float,
    joint_frictionloss: float,
    joint_armature: float,
) -> BuildOptions:
    """Validate every option before any work (ConfigurationError naming the option)."""
    mass_scale = _positive("mass_scale", mass_scale)
    if integrator not in INTEGRATORS:
        raise ConfigurationError(
            f"build_mjmodel: unknown integrator {integrator!r}; use one of {list(INTEGRATORS)}"
        )
    if cone not in ("elliptic", "pyramidal"):
        raise ConfigurationError(
            f"build_mjmodel: cone must be 'elliptic' or 'pyramidal', got {cone!r}"
        )
    joint = {
        "joint_damping": joint_damping,
        "joint_frictionloss": joint_frictionloss,
        "joint_armature": joint_armature,
    }
    for lbl, x in joint.items():
        if not (math.isfinite(float(x)) and float(x) >= 0):
            raise ConfigurationError(f"build_mjmodel: {lbl} must be >= 0, got {x!r}")
    mu = _positive("friction (mu)", friction)
    ground = Ground(
        mu, _solref(ground_solref, ground_stiffness, ground_damping), tuple(ground_solimp)
    )
    return BuildOptions(
        floor=robot.floating_base if floor is None else bool(floor),
        ground=ground,
        mass_scale=mass_scale,
        inertia_scale=mass_scale
        if inertia_scale is None
        else _positive("inertia_scale", inertia_scale),
        timestep=_positive("timestep [s]", timestep),
        integrator=integrator,
        cone=cone,
        joint_damping=float(joint_damping),
        joint_frictionloss=float(joint_frictionloss),
        joint_armature=float(joint_armature),
    )


def _solref(
    ground_solref: tuple[float, float] | None,
    ground_stiffness: float | None,
    ground_damping: float | None,
) -> tuple[float, float]:
    """MuJoCo solref of the floor contacts: direct (-stiffness, -damping) when a stiffness is
    given, else (timeconst, dampratio) (default (0.02, 1.0) for None)."""
    if ground_stiffness is not None:
        k = _positive("ground_stiffness [N/m]", ground_stiffness)
        c = 0.0 if ground_damping is None else float(ground_damping)
        if not (math.isfinite(c) and c >= 0):
            raise ConfigurationError(
                f"build_mjmodel: ground_damping must be >= 0 N s/m, got {ground_damping!r}"
            )
        return (-k, -c)
    if ground_damping is not None:
        raise ConfigurationError(
            "build_mjmodel: ground_damping needs ground_stiffness (direct solref form)"
        )
    if ground_solref is None:
        return (0.02, 1.0)
    if len(ground_solref) != 2:
        raise ConfigurationError(
            f"build_mjmodel: ground_solref must be (timeconst, dampratio), got {ground_solref!r}"
        )
    return (
        _positive("ground_solref timeconst [s]", ground_solref[0]),
        _positive("ground_solref dampratio", ground_solref[1]),
    )


def sole_boxes_of(
    robot: RobotModel, sole_boxes: dict[str, tuple[float, ...]] | None
) -> dict[str, tuple[float, ...]]:
    """Validated sole boxes, frame -> (lx, ly, lz, ox, oy) [m] (None: :func:`default_sole_boxes`)."""
    boxes_in = default_sole_boxes(robot) if sole_boxes is None else dict(sole_boxes)
    boxes: dict[str, tuple[float, ...]] = {}
    for frame, box in boxes_in.items():
        if frame not in robot.frame_names:
            raise UnknownFrameError(frame, _link_frames(robot), what="sole frame")
        boxes[frame] = _sole_box_tuple(frame, box)
    return boxes


def contact_points_of(
    robot: RobotModel,
    points: dict[str, float | None] | None,
    boxes: dict[str, tuple[float, ...]],
) -> dict[str, float | None]:
    """Validated point contacts, frame -> ball radius [m] > 0 or None (the link's own geoms)."""
    out: dict[str, float | None] = {}
    for frame, r in (points or {}).items():
        if frame not in robot.frame_names:
            raise UnknownFrameError(frame, _link_frames(robot), what="contact frame")
        if frame in boxes:
            raise ConfigurationError(f"frame {frame!r} has both a sole box and a point contact")
        if r is not None:
            r = _positive(f"radius of the point contact on {frame!r} [m]", r)
        out[frame] = r
    return out


__all__ = [
    "contact_points_of",
    "TALOS_SOLE_BOX",
    "INTEGRATORS",
    "Ground",
    "BuildOptions",
    "validate_options",
    "sole_boxes_of",
    "default_sole_boxes",
]
