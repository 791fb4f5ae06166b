"""Build a MuJoCo model (``mujoco.MjModel``) that is the same multibody as a :class:`RobotModel`.

:func:`build_mjmodel` turns a robot of :mod:`mptc.robots` (URDF or MJCF source) into a MuJoCo
plant for contact simulation:

* **Same dynamics as Pinocchio.** Link inertials are taken exactly as written in the URDF
  (``inertiafromgeom="false"``, ``balanceinertia="false"``, ``fusestatic="false"``,
  ``alignfree="false"``); joint damping, dry friction (``frictionloss``) and armature from the
  URDF ``<dynamics>`` tags are set to zero unless asked for (``joint_damping`` ...), because the
  controller's Pinocchio model has none; an MJCF file's own joint ``armature`` (which
  Pinocchio's MJCF reader keeps in ``model.armature``, in M), ``damping`` and
  ``frictionloss`` are kept, the asked ones added (issue 21 item 5). A floating-base robot gets a free joint
  ``root_joint`` on its root body. Joints that the Pinocchio model has *locked*
  (:meth:`RobotModel.reduced`, e.g. ``talos_legs``) are removed and their bodies welded at the
  locked angle, which is recovered from the reduced Pinocchio model itself (so any ``q_lock``
  works). ``tests/test_mujoco.py`` proves M and the bias forces equal Pinocchio's to 1e-8.
* **Actuators.** One torque motor per actuated joint, in ``robot.joint_names`` order
  (actuator ``i`` drives ``robot.joint_names[i]``), gear 1, ``ctrlrange = +-effort limit``
  (``ctrllimited``; a zero or infinite limit leaves the motor unlimited).
* **Feet.** A box contact geom under each named sole frame (``sole_boxes``), its bottom face
  in the sole frame's xy plane (z = 0), plus a site at the sole frame origin; a ball (or the
  link's own geoms) for each point contact (``contact_points``,
  :mod:`mptc.sim.mujoco_contacts`). Scenarios declare both from their ``contacts``, for any
  robot. Talos default of the Python API (``sole_boxes=None``; the Talos scenario files state
  the same box): 0.214 m x 0.134 m x 0.02 m, centre 6.6 mm behind the sole frame origin; this
  is the footprint of the bottom centimetre of Talos's own foot collision mesh
  (``ankle_X_collision.stl``: x in [-0.1134, 0.1003] m, y in [-0.0672, 0.0672] m in the sole
  frame), i.e. the real foot plate (~0.20 m x 0.13 m).
* **Floor and collisions.** A plane at z = 0 (default for floating-base robots). Contacts:
  floor <-> sole boxes and floor <-> every other robot collision geom (the URDF collision
  meshes, loaded with ``package://`` paths rewritten to the example-robot-data folder; meshes
  that cannot be found are dropped; a URDF with no ``<collision>`` element at all: its visual
  elements), so that a fall is both physical and detectable; no robot self-collision.
* **Massless links.** A URDF link with no ``<inertial>`` that moves (between the 1-DoF joints
  of a 2- or 3-DoF hip) gets :data:`MASSLESS_BODY` (MuJoCo refuses massless moving bodies).
  The foot's own collision mesh is disabled: the sole box stands for the foot.
* **Ground contact.** Friction ``mu`` (sliding; MuJoCo combines geom frictions by max, both
  sides get ``mu``), ``condim`` 3 (point contacts with friction; a box on a plane gets up to
  4 corner contacts, which also resist yaw torque) and an elliptic cone by default. Stiffness:
  ``ground_solref=(timeconst [s], dampratio)`` (MuJoCo's own form) or
  ``ground_stiffness`` [N/m per unit of impedance] with ``ground_damping`` [N s/m], passed as
  MuJoCo's direct form ``solref=(-stiffness, -damping)``.

Steps of :func:`build_mjmodel`, one function each: validate the options
(:mod:`mptc.sim.mujoco_options`), parse the source (:func:`~mptc.sim.mujoco_source.parse_source`),
add the free joint, lock the joints the Pinocchio model has locked
(:func:`~mptc.sim.mujoco_source.lock_joints`), set the joint dynamics, scale the masses, add
the motors, filter the collisions, add the sole boxes and sites, add the floor, set the
simulation options, compile, and describe the result (:class:`MjBuildInfo`). State conversion
lives in :mod:`mptc.sim.mujoco_convert` (no import of the simulator: no import cycle). (The
module is ~480 lines because a quarter of it documents the plant's modelling choices, here
and in :func:`build_mjmodel`; each step is one short function.)

Integrator: ``"implicitfast"`` (default) or ``"rk4"``, ``"euler"``, ``"implicit"``; timestep
default 1 ms. Measured (2 s of a standing Talos, joint PD Kp 1000 Nm/rad on legs and torso plus
gravity compensation, 1 kHz): implicitfast, euler and rk4 all keep both feet flat with the
same contact force (sum 1.001 x weight, step-to-step jitter 0.7 N at solref 0.005 s; 1.3 N at
0.002 s; 0.3 N at 0.02 s) and the same penetration (0.18 mm at 0.005 s; 0.8 mm at 0.02 s);
rk4 costs ~3-4x more per step (~130-190 us vs ~40-60 us), so implicitfast is the default.
Elliptic and pyramidal cones behave the same here. (Joint damping lives in the controller, not
in MuJoCo, so implicitfast's implicit damping does not help it: a 1 kHz PD with Kd dt / M_ii > 2
on light joints -- Talos grippers and wrists with Kd = 63 -- chatters in every integrator.)
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mptc.errors import ContactGeometryError, ModelError
from mptc.extras import needs
from mptc.model import RobotModel
from mptc.sim.mujoco_contacts import (
    ROBOT_CONAFFINITY,
    ROBOT_CONTYPE,
    add_balls,
    add_contact_geom,
    add_site,
    check_contact_geometry,
    foot_bodies,
)
from mptc.sim.mujoco_convert import frame_in_body, index_map
from mptc.sim.mujoco_obstacles import (
    Obstacle,
    RobotGeom,
    add_obstacles,
    add_robot_geom,
    check_unique,
)
from mptc.sim.mujoco_options import (
    INTEGRATORS,
    TALOS_SOLE_BOX,
    BuildOptions,
    Ground,
    contact_points_of,
    default_sole_boxes,
    sole_boxes_of,
    validate_options,
)
from mptc.sim.mujoco_source import (
    FREE_JOINT_NAME,
    is_urdf,
    joint_type_name,
    lock_joints,
    parse_source,
    quat_rotate,
)

with needs("sim"):
    import mujoco

#: Name of the floor geom.
FLOOR_NAME = "floor"

_FLOOR_CONTYPE, _FLOOR_CONAFFINITY = 1, 0


@dataclass
class MjBuildInfo:
    """What :func:`build_mjmodel` built, with the indices the simulator needs.

    All index arrays follow ``robot.joint_names`` (actuated joints, Pinocchio velocity order).
    """

    robot_name: str
    floating_base: bool
    joint_names: list[str]
    qpos_adr: np.ndarray  # (n_act,) MuJoCo qpos index of each actuated joint
    dof_adr: np.ndarray  # (n_act,) MuJoCo qvel/dof index of each actuated joint
    actuator_ids: np.ndarray  # (n_act,) actuator driving each actuated joint
    free_qpos_adr: int | None  # qpos index of the free joint (7 entries) or None
    free_dof_adr: int | None  # dof index of the free joint (6 entries) or None
    root_body: int  # MuJoCo body id of the robot's root body
    floor_geom: int | None
    sole_frames: list[str] = field(default_factory=list)
    sole_geoms: dict[str, int] = field(default_factory=dict)  # frame -> box geom id
    sole_sites: dict[str, int] = field(default_factory=dict)  # frame -> site id at frame origin
    sole_bodies: dict[str, int] = field(default_factory=dict)  # frame -> body id
    sole_boxes: dict[str, tuple[float, ...]] = field(
        default_factory=dict
    )  # frame -> (lx,ly,lz,ox,oy)
    #: point contacts: frame -> ball radius [m], None where the link's own geoms are the contact
    contact_points: dict[str, float | None] = field(default_factory=dict)
    #: every contact frame (boxes, then points) -> the geoms whose floor contacts are its own
    contact_geoms: dict[str, list[int]] = field(default_factory=dict)
    locked_joints: dict[str, float] = field(default_factory=dict)  # removed joint -> value
    timestep: float = 1e-3
    integrator: str = "implicitfast"
    friction: float = 1.0
    ground_solref: tuple[float, float] = (0.0, 0.0)
    mass_mujoco: float = 0.0  # total mass of the moving bodies [kg]
    mass_pinocchio: float = 0.0
    dropped_meshes: list[str] = field(default_factory=list)  # collision meshes not found
    obstacle_geoms: dict[str, int] = field(default_factory=dict)  # obstacle name -> geom id


# ---------------------------------------------------------------------------- helpers
# ---------------------------------------------------------------------------- main entry
def build_mjmodel(
    robot: RobotModel,
    *,
    floor: bool | None = None,
    sole_boxes: dict[str, tuple[float, ...]] | None = None,
    friction: float = 1.0,
    ground_solref: tuple[float, float] | None = (0.005, 1.0),
    ground_stiffness: float | None = None,
    ground_damping: float | None = None,
    ground_solimp: tuple[float, ...] = (0.95, 0.99, 0.001, 0.5, 2.0),
    mass_scale: float = 1.0,
    inertia_scale: float | None = None,
    timestep: float = 1e-3,
    integrator: str = "implicitfast",
    cone: str = "elliptic",
    joint_limits: bool = True,
    joint_damping: float = 0.0,
    joint_frictionloss: float = 0.0,
    joint_armature: float = 0.0,
    collision_meshes: bool = True,
    locked_joints: dict[str, float] | None = None,
    obstacles: list[Obstacle] | None = None,
    robot_geoms: list[RobotGeom] | None = None,
    contact_points: dict[str, float | None] | None = None,
) -> tuple[mujoco.MjModel, MjBuildInfo]:
    """A MuJoCo model of ``robot`` with motors, sole boxes and a floor (see the module doc).

    Parameters
    ----------
    robot: the controller's model; ``robot.source`` must be the URDF or MJCF (.xml) file.
    floor: add the plane z = 0; None (default): for floating-base robots only (a fixed-base
        robot such as ``talos_left_leg`` hangs from its base at the world origin, below z = 0).
    sole_boxes: ``{frame: (length_x, width_y, thickness_z[, centre_x, centre_y])}`` [m] in the
        sole frame; the box's bottom face lies in the frame's z = 0 plane. None: Talos's feet
        (:data:`TALOS_SOLE_BOX`) when the robot has them, else no boxes; ``{}``: none.
    friction: sliding friction coefficient mu > 0 of floor and robot geoms.
    ground_solref: (timeconst [s], dampratio) of the floor contacts (MuJoCo's default form);
        keep timeconst >= 2 timestep. Ignored when ``ground_stiffness`` is given.
    ground_stiffness, ground_damping: direct form, solref = (-stiffness, -damping) [N/m, N s/m].
    ground_solimp: MuJoCo solimp of the floor contacts (dmin, dmax, width [m], mid, power).
    mass_scale, inertia_scale: multiply every body's mass / rotational inertia (inertia_scale
        defaults to mass_scale), as :meth:`RobotModel.scaled`: a plant with model error.
    timestep: MuJoCo timestep [s]; integrator: "implicitfast" | "rk4" | "euler" | "implicit";
    cone: "elliptic" | "pyramidal" friction cone.
    joint_limits: keep the URDF joint ranges as MuJoCo limit constraints.
    joint_damping [Nm s/rad], joint_frictionloss [Nm], joint_armature [kg m^2]: set on every
        actuated joint (default 0 so that the dynamics equal Pinocchio's); added to an MJCF
        file's own.
    collision_meshes: load the URDF collision meshes (for falls); False drops them.
    locked_joints: values of joints the Pinocchio model has locked; None infers them.
    obstacles: static obstacles of the world (:class:`~mptc.sim.mujoco_obstacles.Obstacle`);
    robot_geoms: collision geoms added at robot frames
        (:class:`~mptc.sim.mujoco_obstacles.RobotGeom`); see :mod:`mptc.sim.mujoco_obstacles`.
    contact_points: ``{frame: radius [m] | None}``: a ball of that radius centred at the
        frame origin (a point contact), or None: the frame's link's own collision geoms are
        the contact (refused when it has none). Surfaces are ``sole_boxes``. Declarations
        that put a sole or a ball inside the foot are refused
        (:func:`~mptc.sim.mujoco_contacts.check_contact_geometry`).

    Raises ModelError (unusable robot source, unknown joint) and ConfigurationError / an
    UnknownFrameError (a ModelError) listing the valid frames for bad options.
    """

    opts = validate_options(
        robot, floor, friction, ground_solref, ground_stiffness, ground_damping, ground_solimp,
        mass_scale, inertia_scale, timestep, integrator, cone,
        joint_damping, joint_frictionloss, joint_armature,
    )  # fmt: skip
    boxes = sole_boxes_of(robot, sole_boxes)
    points = contact_points_of(robot, contact_points, boxes)
    spec, src, dropped = parse_source(robot, collision_meshes)
    had_free = _add_free_joint(spec, robot, src)
    locked = lock_joints(spec, robot, src, had_free, locked_joints)
    _set_joint_dynamics(spec, robot, src, opts, joint_limits)
    _scale_masses(spec, opts.mass_scale, opts.inertia_scale)
    if is_urdf(src):  # an MJCF body without <inertial> has its geoms' mass
        _weigh_massless_bodies(spec)
    _add_motors(spec, robot)
    sole_bodies = {frame: _sole_body_name(spec, robot, frame) for frame in [*boxes, *points]}
    feet = {frame: foot_bodies(spec, body) for frame, body in sole_bodies.items()}
    own = [f for f, r in points.items() if r is None]  # the link's own geoms are the contact
    _check_feet(spec, robot, src, feet, boxes, points)
    _set_collisions(spec, {f: b for f, b in feet.items() if f not in own}, opts.ground)
    _add_soles(spec, robot, boxes, sole_bodies, opts.ground)
    _add_interaction(spec, robot, obstacles or [], robot_geoms or [])
    where = {f: _frame_in_body(spec, robot, f, sole_bodies[f]) for f in points}
    balls = {f: r for f, r in points.items() if r is not None}
    add_balls(spec, {f: where[f][0] for f in where}, balls, sole_bodies, opts.ground)
    for f in own:  # a site at the point, where its wrench is measured
        add_site(spec.body(sole_bodies[f]), f"site_{f}", where[f][0])
    if opts.floor:
        _add_floor(spec, opts.ground)
    _set_options(spec, robot, opts)
    m = _compile(spec, robot, src)
    info = _make_info(m, robot, boxes, locked, opts, dropped)
    _add_point_info(m, info, points, {f: _geoms_of(m, feet[f]) for f in own})
    info.obstacle_geoms = {
        o.name: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, o.geom_name) for o in obstacles or []
    }
    return m, info


# ---------------------------------------------------------------------------- build steps
def _check_feet(
    spec: mujoco.MjSpec,
    robot: RobotModel,
    src: Path,
    feet: dict[str, set[str]],
    boxes: dict[str, tuple[float, ...]],
    points: dict[str, float | None],
) -> None:
    """Refuse a point contact without radius on a link without geometry, and declarations
    inside the foot (:func:`~mptc.sim.mujoco_contacts.check_contact_geometry`), on a model
    compiled before the feet's own geoms are disabled (compiling drops disabled geoms)."""
    if not feet:
        return
    bare = _compile(spec, robot, src)
    foot_geoms = {f: _geoms_of(bare, feet[f]) for f in feet}
    for f, r in points.items():
        if r is None and not foot_geoms[f]:
            raise ContactGeometryError(
                f,
                f"point contact on frame {f!r} has no geometry: its link "
                f"({', '.join(sorted(feet[f]))}) has no collision geom in {src.name} and no "
                "radius is given; give the contact a 'radius' [m] (a ball foot is built) or "
                "put it on a link with collision geometry",
            )
    check_contact_geometry(bare, robot, foot_geoms, list(boxes), points)


def _add_point_info(
    m: mujoco.MjModel,
    info: MjBuildInfo,
    points: dict[str, float | None],
    own_geoms: dict[str, list[int]],
) -> None:
    """The point contacts' entries of ``info``: frames after the boxes, their geoms (the
    ball, or the link's own ``own_geoms``), sites and bodies; ``contact_geoms`` of all."""
    info.contact_points = dict(points)
    info.sole_frames = [*info.sole_boxes, *points]
    for f in points:
        own = own_geoms.get(f)
        info.sole_geoms[f] = (
            own[0] if own else mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"ball_{f}")
        )
        info.sole_sites[f] = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"site_{f}")
        info.sole_bodies[f] = int(m.geom_bodyid[info.sole_geoms[f]])
    info.contact_geoms = {f: [g] for f, g in info.sole_geoms.items()} | {
        f: list(gs) for f, gs in own_geoms.items()
    }


def _compile(spec: mujoco.MjSpec, robot: RobotModel, src: Path) -> mujoco.MjModel:
    try:
        return spec.compile()
    except ValueError as exc:
        hint = ""
        if "inertia" in str(exc):  # MuJoCo checks what Pinocchio does not (issue 21 item 4)
            hint = (
                "; for a URDF, the scenario key robot.repair_inertias: true makes the link "
                "inertias physical (mptc.robot_files.physical_copy in Python)"
            )
        raise ModelError(
            f"MuJoCo could not compile the model of {robot.name} ({src}): {exc}{hint}"
        ) from exc


def _geoms_of(m: mujoco.MjModel, bodies: set[str]) -> list[int]:
    """The geoms of the named bodies, the contact geoms built here excepted."""
    ids = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b) for b in bodies}
    out = []
    for g in range(m.ngeom):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
        if int(m.geom_bodyid[g]) in ids and not name.startswith(("sole_", "ball_")):
            out.append(g)
    return out


def _add_free_joint(spec: mujoco.MjSpec, robot: RobotModel, src: Path) -> bool:
    """Give a floating-base robot's root body the free joint ``root_joint`` unless the source
    has one; returns whether it had one. Raises ModelError for a fixed base with a free joint."""
    root = spec.worldbody.first_body()
    if root is None:
        raise ModelError(f"{src}: no body under the world body")
    free = [j for j in spec.joints if joint_type_name(j) == "mjJNT_FREE"]
    if robot.floating_base:
        if not free:
            fj = root.add_freejoint()
            fj.name = FREE_JOINT_NAME
        elif len(free) > 1:
            raise ModelError(f"{src}: {len(free)} free joints; one floating robot is supported")
    elif free:
        raise ModelError(
            f"{robot.name}: fixed-base model but {src} has a free joint {free[0].name!r}"
        )
    return bool(free)


def _set_joint_dynamics(
    spec: mujoco.MjSpec, robot: RobotModel, src: Path, opts: BuildOptions, joint_limits: bool
) -> None:
    """Damping, friction loss and armature of the actuated joints: an MJCF file's own (the
    controller's Pinocchio model has its armature; damping and friction loss are the plant's,
    outside M and the bias forces) plus the asked ones; a URDF's are dropped (MuJoCo reads its
    ``<dynamics>``, the controller's model has no armature), the asked ones set. No spring
    (a warning when an MJCF has one); joint limits off unless ``joint_limits``."""
    keep = not is_urdf(src)
    springs = []
    for n in robot.joint_names:
        j = spec.joint(n)
        damping = float(np.asarray(j.damping, float).ravel()[0]) if keep else 0.0
        # MuJoCo 4: damping and stiffness are polynomial coefficient vectors
        j.damping = _poly(j.damping, damping + opts.joint_damping)
        if np.any(np.asarray(j.stiffness, float) != 0):
            springs.append(n)
        j.stiffness = _poly(j.stiffness, 0.0)
        j.frictionloss = (float(j.frictionloss) if keep else 0.0) + opts.joint_frictionloss
        j.armature = (float(j.armature) if keep else 0.0) + opts.joint_armature
        if not joint_limits:
            j.limited = mujoco.mjtLimited.mjLIMITED_FALSE
    if springs and keep:
        warnings.warn(
            f"{src.name}: joint springs (stiffness) of {', '.join(springs)} dropped: the "
            "controller's model has none",
            stacklevel=3,
        )


def _scale_masses(spec: mujoco.MjSpec, mass_scale: float, inertia_scale: float) -> None:
    """Multiply every body's mass and rotational inertia (a plant with model error)."""
    if mass_scale == 1.0 and inertia_scale == 1.0:
        return
    for b in spec.bodies:
        if b.name == "world" or b is spec.worldbody:
            continue
        if not b.explicitinertial and list(b.geoms):
            spec.adopt_inertial(b)  # MJCF inertia from geoms: make it explicit first
        b.mass = b.mass * mass_scale
        fi = np.asarray(b.fullinertia, float)
        if np.all(np.isfinite(fi)) and np.any(fi != 0):
            b.fullinertia = fi * inertia_scale
        b.inertia = np.asarray(b.inertia, float) * inertia_scale


#: [kg], [kg m^2] the mass and principal moments a moving body without any gets in the plant
#: (:func:`_weigh_massless_bodies`)
MASSLESS_BODY = (1e-9, 1e-12)


def _weigh_massless_bodies(spec: mujoco.MjSpec) -> None:
    """Give each moving body of a URDF without an inertial (a link with no ``<inertial>``)
    :data:`MASSLESS_BODY`: MuJoCo refuses massless moving bodies, and URDFs chain the 1-DoF
    joints of a 2- or 3-DoF hip through such links (human.urdf's ``*_virtual``). The
    controller's model keeps them massless; the joints they carry move the links below, so
    the mass matrices differ by about 1e-9."""
    for body in spec.bodies:
        if body.name != "world" and not body.explicitinertial and len(body.joints):
            body.explicitinertial = True
            body.mass, body.ipos = MASSLESS_BODY[0], [0.0, 0.0, 0.0]
            body.inertia = [MASSLESS_BODY[1]] * 3
            body.fullinertia = [float("nan")] * 6


def _add_motors(spec: mujoco.MjSpec, robot: RobotModel) -> None:
    """One torque motor ``motor_<joint>`` per actuated joint (``robot.joint_names`` order),
    gear 1, ctrlrange +-effort limit (unlimited for a zero or infinite limit); the source's
    own actuators are removed."""
    for a in list(spec.actuators):
        spec.delete(a)
    for i, n in enumerate(robot.joint_names):
        a = spec.add_actuator()
        a.name = f"motor_{n}"
        a.target = n
        a.trntype = mujoco.mjtTrn.mjTRN_JOINT
        a.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        a.biastype = mujoco.mjtBias.mjBIAS_NONE
        gp = np.zeros(len(a.gainprm))
        gp[0] = 1.0
        a.gainprm = gp
        a.biasprm = np.zeros(len(a.biasprm))
        g = np.zeros(6)
        g[0] = 1.0
        a.gear = g
        lim = float(robot.effort_limit[i])
        if math.isfinite(lim) and lim > 0:
            a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            a.ctrlrange = np.array([-lim, lim])
        else:
            a.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE


def _set_collisions(spec: mujoco.MjSpec, feet: dict[str, set[str]], ground: Ground) -> None:
    """Robot geoms collide with the floor only (never with each other), with the ground's
    contact parameters; the feet's own geoms (``feet``: contact frame -> the bodies of its
    foot, :func:`~mptc.sim.mujoco_contacts.foot_bodies`) are disabled (the sole boxes and
    balls stand for them)."""
    disabled: set[str] = set().union(*feet.values()) if feet else set()
    for g in spec.geoms:
        if g.parent is spec.worldbody:
            continue
        if g.parent.name in disabled:
            g.contype, g.conaffinity = 0, 0
        else:
            g.contype, g.conaffinity = ROBOT_CONTYPE, ROBOT_CONAFFINITY
        ground.apply(g)


def _add_soles(
    spec: mujoco.MjSpec,
    robot: RobotModel,
    boxes: dict[str, tuple[float, ...]],
    sole_bodies: dict[str, str],
    ground: Ground,
) -> None:
    """A box geom ``sole_<frame>`` (bottom face in the frame's z = 0 plane, massless, condim 3)
    and a site ``site_<frame>`` at the frame origin, on the body each sole frame moves with."""
    for frame, (lx, ly, lz, ox, oy) in boxes.items():
        body = spec.body(sole_bodies[frame])
        pos, quat = _frame_in_body(spec, robot, frame, sole_bodies[frame])
        centre = pos + quat_rotate(quat, np.array([ox, oy, lz / 2]))
        size = np.array([lx / 2, ly / 2, lz / 2])
        g = add_contact_geom(body, f"sole_{frame}", mujoco.mjtGeom.mjGEOM_BOX, size, centre, ground)
        g.quat = quat
        add_site(body, f"site_{frame}", pos, quat)


def _add_interaction(
    spec: mujoco.MjSpec, robot: RobotModel, obstacles: list[Obstacle], geoms: list[RobotGeom]
) -> None:
    """The obstacles in the world and the declared collision geoms on the robot's bodies
    (each on the body its frame moves with, as the sole boxes)."""
    check_unique(obstacles, geoms)
    add_obstacles(spec, obstacles)
    for g in geoms:
        robot.frame_id(g.frame)  # UnknownFrameError listing the frames
        body = _sole_body_name(spec, robot, g.frame)
        pos, quat = _frame_in_body(spec, robot, g.frame, body)
        add_robot_geom(spec, g, body, pos, quat)


def _add_floor(spec: mujoco.MjSpec, ground: Ground) -> None:
    """The plane z = 0 (geom ``floor``)."""
    g = spec.worldbody.add_geom()
    g.name = FLOOR_NAME
    g.type = mujoco.mjtGeom.mjGEOM_PLANE
    g.size = np.array([0.0, 0.0, 0.05])
    g.contype, g.conaffinity = _FLOOR_CONTYPE, _FLOOR_CONAFFINITY
    ground.apply(g)
    g.condim = 3


def _set_options(spec: mujoco.MjSpec, robot: RobotModel, opts: BuildOptions) -> None:
    """Timestep, integrator, friction cone, Pinocchio's gravity; auto-reset off."""
    opt = spec.option
    opt.timestep = opts.timestep
    opt.integrator = INTEGRATORS[opts.integrator]
    opt.cone = (
        mujoco.mjtCone.mjCONE_ELLIPTIC
        if opts.cone == "elliptic"
        else mujoco.mjtCone.mjCONE_PYRAMIDAL
    )
    opt.gravity = np.asarray(robot.model.gravity.linear, float)
    # a diverging simulation must show NaN (like the Pinocchio simulator), not silently
    # restart from qpos0 as MuJoCo's auto-reset would
    opt.disableflags = int(opt.disableflags) | int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)


def _poly(old, first: float):
    """A coefficient vector shaped like ``old`` (scalar in MuJoCo < 4) with only ``first``."""
    arr = np.asarray(old, float)
    if arr.ndim == 0:
        return float(first)
    out = np.zeros(arr.shape)
    out[0] = first
    return out


def _sole_body_name(spec: mujoco.MjSpec, robot: RobotModel, frame: str) -> str:
    """The MuJoCo body a sole frame moves with: the body of the same name (URDF links and MJCF
    bodies), else the body of the frame's parent joint."""
    if spec.body(frame) is not None:
        return frame
    fr = robot.model.frames[robot.frame_id(frame)]
    jname = robot.model.names[fr.parentJoint]
    j = spec.joint(jname) if fr.parentJoint > 0 else None
    if j is None:
        if robot.floating_base and fr.parentJoint == 1:
            return spec.worldbody.first_body().name
        raise ModelError(f"{robot.name}: no MuJoCo body found for sole frame {frame!r}")
    return j.parent.name


def _frame_in_body(
    spec: mujoco.MjSpec, robot: RobotModel, frame: str, body: str
) -> tuple[np.ndarray, np.ndarray]:
    """Placement (pos, quat w,x,y,z) of a Pinocchio frame in a MuJoCo body's frame."""
    if body == frame:
        return np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])
    m = spec.compile()
    bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body)
    pos, R = frame_in_body(m, index_map(m, robot), robot, frame, bid)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, R.ravel())
    return pos, quat


def _make_info(
    m: mujoco.MjModel,
    robot: RobotModel,
    boxes: dict[str, tuple[float, ...]],
    locked: dict[str, float],
    opts: BuildOptions,
    dropped: list[str],
) -> MjBuildInfo:
    imap = index_map(m, robot)
    act_ids = np.array(
        [
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"motor_{n}")
            for n in robot.joint_names
        ],
        dtype=int,
    )
    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, FLOOR_NAME)
    info = MjBuildInfo(
        robot_name=robot.name,
        floating_base=robot.floating_base,
        joint_names=list(robot.joint_names),
        qpos_adr=imap.qpos_adr,
        dof_adr=imap.dof_adr,
        actuator_ids=act_ids,
        free_qpos_adr=imap.free_qpos_adr if imap.floating_base else None,
        free_dof_adr=imap.free_dof_adr if imap.floating_base else None,
        root_body=imap.root_body,
        floor_geom=floor if floor >= 0 else None,
        sole_frames=list(boxes),
        sole_geoms={f: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"sole_{f}") for f in boxes},
        sole_sites={f: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"site_{f}") for f in boxes},
        sole_bodies={},
        sole_boxes=dict(boxes),
        locked_joints=dict(locked),
        timestep=opts.timestep,
        integrator=opts.integrator,
        friction=opts.ground.mu,
        ground_solref=opts.ground.solref,
        mass_mujoco=float(m.body_mass[m.body_weldid != 0].sum()),
        mass_pinocchio=robot.mass,
        dropped_meshes=list(dropped),
    )
    info.sole_bodies = {f: int(m.geom_bodyid[g]) for f, g in info.sole_geoms.items()}
    return info


def mj_body_name(m: mujoco.MjModel, body_id: int) -> str:
    return mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, int(body_id)) or f"body{body_id}"


__all__ = [
    "build_mjmodel",
    "MjBuildInfo",
    "TALOS_SOLE_BOX",
    "FREE_JOINT_NAME",
    "FLOOR_NAME",
    "INTEGRATORS",
    "default_sole_boxes",
    "mj_body_name",
]
