"""Collision geometry of declared contacts in the MuJoCo plant (steps of
:func:`mptc.sim.mujoco_build.build_mjmodel`), for any robot:

* a **surface** contact: a box (``sole_boxes``), bottom face in the contact frame's z = 0
  plane (added by ``mujoco_build._add_soles``);
* a **point** contact with a radius: a ball of that radius centred at the contact point
  (:func:`add_balls`), the point of the controller's force;
* a **point** contact without a radius: the link's own collision geometry (the geoms of the
  foot, :func:`foot_geoms`) is the contact; a link without any is refused.

:func:`check_contact_geometry` refuses, at the robot's reference posture, a declaration that
puts the sole plane (or a ball's bottom) inside the foot, i.e. above the lowest point of the
foot's own collision geometry along the contact normal by more than
:data:`INSIDE_TOLERANCE_M`: the declared sole would then never touch the floor first.
The lowest point of a geom along a direction is its support function
(:func:`lowest_along`): exact for spheres, boxes, capsules, cylinders, ellipsoids and meshes.
"""

from __future__ import annotations

import math

import numpy as np

from mptc.errors import ContactGeometryError
from mptc.extras import needs
from mptc.model import RobotModel
from mptc.sim.mujoco_convert import index_map, pin_to_mj_state
from mptc.sim.mujoco_options import Ground

with needs("sim"):
    import mujoco

#: [m] how far the foot's own geometry may reach below a declared sole plane or ball bottom
INSIDE_TOLERANCE_M = 0.005

_G = mujoco.mjtGeom


def rigid_subtree(body) -> set[str]:
    """Names of ``body`` and of the descendants welded to it (no joint in between)."""
    out = {body.name}
    for child in body.bodies:
        if not list(child.joints):
            out |= rigid_subtree(child)
    return out


def foot_bodies(spec: mujoco.MjSpec, body_name: str) -> set[str]:
    """The rigid body a contact moves with: ``body_name`` up to (and including) its nearest
    jointed ancestor, and every joint-free body hanging from that ancestor."""
    b = spec.body(body_name)
    while (
        b is not None and not list(b.joints) and b.parent is not None and b.parent.name != "world"
    ):
        b = b.parent
    return rigid_subtree(b) if b is not None else set()


#: collision bits of robot geoms that touch the floor (contype 0, conaffinity 1): the floor's
#: contype matches their conaffinity, robot geoms never collide with each other
ROBOT_CONTYPE, ROBOT_CONAFFINITY = 0, 1


def add_contact_geom(
    body, name: str, kind: mujoco.mjtGeom, size: np.ndarray, pos: np.ndarray, ground: Ground
):
    """A massless geom of a declared contact on ``body`` that touches the floor (condim 3,
    the ground's parameters), shown in group 3."""
    g = body.add_geom()
    g.name, g.type, g.size, g.pos = name, kind, size, pos
    g.contype, g.conaffinity = ROBOT_CONTYPE, ROBOT_CONAFFINITY
    g.condim = 3
    ground.apply(g)
    g.mass = 0.0
    g.group = 3
    g.rgba = np.array([0.9, 0.5, 0.1, 0.6])
    return g


def add_site(body, name: str, pos: np.ndarray, quat: np.ndarray | None = None) -> None:
    """A site (where a contact's wrench is measured) on ``body``."""
    s = body.add_site()
    s.name, s.pos = name, pos
    if quat is not None:
        s.quat = quat


def add_balls(
    spec: mujoco.MjSpec,
    positions: dict[str, np.ndarray],
    radii: dict[str, float],
    bodies: dict[str, str],
    ground: Ground,
) -> None:
    """A massless sphere geom ``ball_<frame>`` of radius ``radii[frame]`` [m] centred at
    ``positions[frame]`` (in the body's frame) on body ``bodies[frame]``, colliding with the
    floor (condim 3), and a site ``site_<frame>`` there."""
    for frame, r in radii.items():
        body, pos = spec.body(bodies[frame]), positions[frame]
        add_contact_geom(body, f"ball_{frame}", _G.mjGEOM_SPHERE, np.array([r, 0, 0]), pos, ground)
        add_site(body, f"site_{frame}", pos)


def lowest_along(m: mujoco.MjModel, d: mujoco.MjData, g: int, n: np.ndarray) -> float | None:
    """min over the points x of geom ``g`` of n . x [m] (world, at the kinematics of ``d``);
    None for planes, height fields and SDFs (no lowest point)."""
    c, R, s = d.geom_xpos[g], d.geom_xmat[g].reshape(3, 3), m.geom_size[g]
    a = R.T @ n  # the direction in the geom's axes
    t = int(m.geom_type[g])
    centre = float(n @ c)
    if t == _G.mjGEOM_SPHERE:
        return centre - s[0]
    if t == _G.mjGEOM_BOX:
        return centre - float(np.abs(a) @ s)
    if t == _G.mjGEOM_CAPSULE:
        return centre - s[1] * abs(a[2]) - s[0]
    if t == _G.mjGEOM_CYLINDER:
        return centre - s[1] * abs(a[2]) - s[0] * math.sqrt(max(0.0, 1.0 - a[2] ** 2))
    if t == _G.mjGEOM_ELLIPSOID:
        return centre - float(np.linalg.norm(s * a))
    if t == _G.mjGEOM_MESH:
        mid = m.geom_dataid[g]
        first, count = m.mesh_vertadr[mid], m.mesh_vertnum[mid]
        return centre + float((m.mesh_vert[first : first + count] @ a).min())
    return None


def reference_kinematics(m: mujoco.MjModel, robot: RobotModel) -> mujoco.MjData:
    """MuJoCo data with the kinematics of ``robot.q_reference``."""
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = pin_to_mj_state(
        index_map(m, robot), robot.q_reference, np.zeros(robot.nv), m.qpos0
    )
    mujoco.mj_kinematics(m, d)
    return d


def check_contact_geometry(
    m: mujoco.MjModel,
    robot: RobotModel,
    foot_geoms: dict[str, list[int]],
    surfaces: list[str],
    radii: dict[str, float | None],
) -> None:
    """ContactGeometryError when, at the reference posture, a sole plane (``surfaces``) or
    a ball's bottom (``radii`` not None) lies inside the foot's own collision geometry
    (``foot_geoms``: frame -> geoms) by more than :data:`INSIDE_TOLERANCE_M`, or a point
    without a radius is not on its link's geometry (within the tolerance)."""
    d = reference_kinematics(m, robot)
    data = robot.model.createData()
    import pinocchio as pin

    pin.framesForwardKinematics(robot.model, data, robot.q_reference)
    for frame, geoms in foot_geoms.items():
        pl = data.oMf[robot.frame_id(frame)]
        if frame in surfaces:
            n, p, what = pl.rotation[:, 2], pl.translation, "the sole plane"
        else:
            r = radii.get(frame)
            n = np.array([0.0, 0.0, 1.0])
            p = pl.translation - (r or 0.0) * n
            what = "the ball's bottom" if r else "the point"
        low = [x for g in geoms if (x := lowest_along(m, d, g, n)) is not None]
        if not low:
            continue
        h = min(low) - float(n @ p)  # < 0: the foot reaches below the declared contact
        if h < -INSIDE_TOLERANCE_M:
            raise ContactGeometryError(
                frame,
                f"contact on frame {frame!r}: {what} is {-h:.4f} m inside the foot (its "
                f"collision geometry reaches {-h:.4f} m further along the contact normal, "
                f"at the reference posture; tolerance {INSIDE_TOLERANCE_M} m): move the "
                f"contact's offset {-h:.4f} m down along its normal (z), onto the foot's "
                "underside",
            )
        if frame not in surfaces and radii.get(frame) is None and h > INSIDE_TOLERANCE_M:
            raise ContactGeometryError(
                frame,
                f"point contact on frame {frame!r} has no radius and is {h:.4f} m below its "
                "link's collision geometry (which is what touches the floor): put the point "
                "on the geometry (offset) or give 'radius' for a ball foot",
            )


__all__ = [
    "INSIDE_TOLERANCE_M",
    "ROBOT_CONAFFINITY",
    "ROBOT_CONTYPE",
    "add_balls",
    "add_contact_geom",
    "add_site",
    "check_contact_geometry",
    "foot_bodies",
    "lowest_along",
    "rigid_subtree",
]
