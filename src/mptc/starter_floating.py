"""The choices behind a floating-base ``mptc new`` starter: posture, feet and contacts.

* **posture** -- an SRDF reference posture found next to the URDF (preferring one whose
  name says standing or half-sitting), or an MJCF file's keyframe (the same preference;
  :func:`mjcf_keyframe`), else the neutral posture with every limited joint
  moved :data:`~mptc.starter_design.LIMIT_MARGIN` of its range inside its limits, then
  (:func:`flat_feet`) the legs turned by a small inverse kinematics so that every foot has
  its neutral orientation (soles flat) and all feet are at one height. The base is put on
  the floor by the scenario (``initial_state.on_ground``).
* **feet** (:func:`find_feet`) -- the robot's geometry at that posture: each link's
  collision geometry (as MuJoCo reads it from the file, else as Pinocchio does), else, for a
  link without any, its visual geometry (read the same way), and for a leg with no geometry
  on any link, its link frames (the lowest one a point foot). A point foot found from visual
  geometry or a frame is a ball of :data:`BALL_RADIUS_M` (the plant may have no collision
  geometry of that link to touch the floor with). :data:`GEOMETRY_SOURCES` names the
  geometry used; the starter's comment says which and why. The feet are the links whose
  lowest point is within :data:`FOOT_BAND_M` of the lowest point of the robot, one per leg
  (the lowest link of each branch of the tree at the base), each at least
  :data:`MIN_LEG_JOINTS` joints from the base (else the robot has no legs: a drone, a
  wheeled base). A foot whose bottom -- its geometry within :data:`FLAT_TOL_M` of its
  lowest point, :data:`BIPED_FLAT_TOL_M` on a biped -- spans at least :data:`MIN_SOLE_M` in
  both horizontal directions is a **surface** contact (a sole: its bottom's rectangle, the
  contact frame at its centre, z up); else a **point** contact: a sphere's centre with its
  radius (a ball foot), or the lowest point of the link's own geometry.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from mptc.errors import ModelError
from mptc.extras import needs
from mptc.model import RobotModel
from mptc.robot_files import inertial_problems
from mptc.robots import KEYFRAME
from mptc.starter_design import LIMIT_MARGIN, _inside_limits

#: [m] links whose lowest point is this close to the robot's lowest point are foot candidates
FOOT_BAND_M = 0.03
#: [m] a foot's bottom: its geometry within this of its lowest point (a ball mesh of 2 cm
#: spans 1.8 cm at 2 mm); a biped's, whose feet must be soles: within BIPED_FLAT_TOL_M
FLAT_TOL_M = 0.002
BIPED_FLAT_TOL_M = 0.01
#: [m] a bottom at least this long and wide is a sole (surface contact)
MIN_SOLE_M = 0.03
#: the QP's sole is this fraction of the footprint (the centre of pressure keeps a margin)
SOLE_FRACTION = 0.8
#: a foot hangs at least this many joints below the base
MIN_LEG_JOINTS = 2
#: [m] the ball of a point foot found from visual geometry or a link frame (the plant
#: needs a geometry to touch the floor with, and the link has no collision geometry)
BALL_RADIUS_M = 0.01
#: SRDF postures preferred for standing, in order (substrings of the name)
STANDING_NAMES = ("stand", "half_sitting", "init", "neutral")


def _mujoco() -> Any:
    """The mujoco module (the "sim" extra: MissingExtraError naming it when absent)."""
    with needs("sim"):
        import mujoco
    return mujoco


@dataclass
class Foot:
    """One foot contact: the link ``frame`` it is rigidly attached to, the contact point at
    ``xyz`` [m] and ``rpy`` [rad] in that frame, and either a sole (``kind`` "surface",
    ``half_lengths`` and the footprint ``box`` [m]) or a point (``radius`` [m] of a ball foot
    centred at the point, None when the link's own geometry touches the floor there)."""

    frame: str
    kind: str
    xyz: np.ndarray
    rpy: np.ndarray
    half_lengths: tuple[float, float] | None = None
    box: tuple[float, float, float] | None = None
    radius: float | None = None
    #: the geometry it was found from (:data:`GEOMETRY_SOURCES`)
    source: str = "collision"


@dataclass
class FloatingDesign:
    """What :func:`design_floating` chose: the posture ``q0`` (base not yet on the floor),
    the SRDF and its posture name (or ``keyframe NAME``, or None), the joint offsets from
    the robot's reference posture, the feet, the base frame, how the posture was found
    (``note``), whether the file needs ``repair_inertias`` and the base's orientation of a
    file drawn with another axis up (``base_rpy``)."""

    q0: np.ndarray
    srdf: Path | None
    reference: str | None
    q_offset: dict[str, float]
    feet: list[Foot]
    base_frame: str
    note: str
    #: the file's inertias need ``robot.repair_inertias: true`` (:func:`needs_inertia_repair`)
    repair_inertias: bool = False
    #: [rad] the base's orientation when the file is drawn with another axis than z up
    #: (``initial_state.base_rpy``, :func:`upright`), else None
    base_rpy: np.ndarray | None = None


def srdf_file(robot: RobotModel) -> Path | None:
    """An SRDF next to the robot's URDF: ``../srdf/<stem>.srdf``, ``<stem>.srdf``, else the
    SRDF of ``../srdf/`` whose name is the longest prefix of the URDF's (``talos.srdf`` for
    ``talos_full_v2.urdf``)."""
    src = Path(robot.source) if robot.source else None
    if src is None or src.suffix.lower() != ".urdf":
        return None
    folder = src.parent.parent / "srdf"
    for cand in (folder / f"{src.stem}.srdf", src.with_suffix(".srdf")):
        if cand.is_file():
            return cand
    prefixes = [p for p in sorted(folder.glob("*.srdf")) if src.stem.startswith(p.stem)]
    return max(prefixes, key=lambda p: len(p.stem)) if prefixes else None


def srdf_posture(robot: RobotModel, srdf: Path) -> tuple[str, np.ndarray] | None:
    """(name, q) of the SRDF's standing posture (:data:`STANDING_NAMES`, else its first),
    None when Pinocchio reads none for this model."""
    model = pin.Model(robot.model)
    try:
        pin.loadReferenceConfigurations(model, str(srdf), False)
    except Exception:  # noqa: BLE001 - an SRDF Pinocchio cannot read offers no posture
        return None
    confs = {e.key(): np.array(e.data(), float) for e in model.referenceConfigurations}
    confs = {k: q for k, q in confs.items() if q.shape == (robot.nq,)}
    if not confs:
        return None
    for word in STANDING_NAMES:
        for name, q in confs.items():
            if word in name.lower():
                return name, q
    name = next(iter(confs))
    return name, confs[name]


def mjcf_keyframe(robot: RobotModel) -> tuple[str, np.ndarray] | None:
    """(name, q) of an MJCF file's standing keyframe (:data:`STANDING_NAMES`, else its
    first), in Pinocchio's order; None for a URDF or a file without keyframes."""
    src = Path(robot.source) if robot.source else None
    if src is None or src.suffix.lower() not in (".xml", ".mjcf"):
        return None
    mujoco = _mujoco()

    from mptc.sim.mujoco_convert import index_map, mj_to_pin_state

    try:
        m = mujoco.MjModel.from_xml_path(str(src))
        imap = index_map(m, robot)
    except Exception:  # noqa: BLE001 - a file MuJoCo cannot read offers no keyframe
        return None
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_KEY, k) or str(k) for k in range(m.nkey)]
    if not names:
        return None
    pick = next((k for w in STANDING_NAMES for k, n in enumerate(names) if w in n.lower()), 0)
    q, _ = mj_to_pin_state(imap, np.array(m.key_qpos[pick]), np.zeros(m.nv))
    return names[pick], q


# ------------------------------------------------------------------------- geometry
def _geom_points(m, g: int) -> np.ndarray:
    """Points of MuJoCo geom ``g`` in its own frame: a mesh's vertices, a box's corners,
    spheres, capsules, cylinders and ellipsoids sampled on their surface."""
    mujoco = _mujoco()

    G = mujoco.mjtGeom
    t, s = int(m.geom_type[g]), m.geom_size[g]
    if t == G.mjGEOM_MESH:
        mid = m.geom_dataid[g]
        a, n = m.mesh_vertadr[mid], m.mesh_vertnum[mid]
        return np.array(m.mesh_vert[a : a + n], float)
    if t == G.mjGEOM_BOX:
        return np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * s
    k = np.arange(200) + 0.5  # a Fibonacci sphere
    phi, th = np.arccos(1 - 2 * k / 200), np.pi * (1 + 5**0.5) * k
    unit = np.c_[np.cos(th) * np.sin(phi), np.sin(th) * np.sin(phi), np.cos(phi)]
    if t == G.mjGEOM_SPHERE:
        return s[0] * unit
    if t == G.mjGEOM_ELLIPSOID:
        return s[:3] * unit
    if t == G.mjGEOM_CAPSULE:
        return np.r_[s[0] * unit + [0, 0, s[1]], s[0] * unit - [0, 0, s[1]]]
    if t == G.mjGEOM_CYLINDER:
        ring = np.c_[np.cos(th[:64]), np.sin(th[:64]), np.zeros(64)] * s[0]
        return np.r_[ring + [0, 0, s[1]], ring - [0, 0, s[1]]]
    return np.zeros((0, 3))


#: where a foot's geometry came from (the starter's comment says which and why)
GEOMETRY_SOURCES = {
    "collision": "its collision geometry",
    "visual": "its visual geometry (the link has no collision geometry MuJoCo or Pinocchio reads)",
    "frame": "its link frame as a point foot (the leg has no geometry at all in the file)",
}


def _geometry_model(robot: RobotModel, visual: bool = False):
    """MuJoCo's model of the robot file, compiled for its geometry only (a URDF's visual
    elements as its geometry when ``visual``): every body gets a unit inertial and meshes a
    shell inertia, so that inertias MuJoCo would refuse (the plant says so when it is built)
    do not hide the feet. None when MuJoCo cannot read it."""
    mujoco = _mujoco()

    from mptc.sim.mujoco_source import parse_source

    try:
        spec, _, _ = parse_source(robot, True, visual)  # collision only unless visual
        for b in spec.bodies:
            if b.name != "world":
                b.explicitinertial = True
                b.mass, b.inertia, b.ipos = 1.0, [1e-3, 1e-3, 1e-3], [0.0, 0.0, 0.0]
                b.fullinertia = [float("nan")] * 6
        for mesh in spec.meshes:
            mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL
        return spec.compile()
    except (ValueError, ModelError):
        return None


@dataclass
class _LinkGeometry:
    """The geometry of one link at a posture: world points and, per geom, its type, size and
    centre in the link frame; ``source`` says which (:data:`GEOMETRY_SOURCES`)."""

    frame: str
    points: np.ndarray
    geoms: list[tuple[int, np.ndarray, np.ndarray]]  # (type, size, centre in the link)
    source: str = "collision"


def _links_geometry(robot: RobotModel, q: np.ndarray) -> list[_LinkGeometry]:
    """Every link with geometry and its points in the world at ``q``: its collision geometry
    (MuJoCo's reading, else Pinocchio's), else its visual geometry (read the same way), and
    for a leg (a branch at the base) with neither on any link, its link frames' origins as
    points (the lowest is a point foot at the link frame)."""
    links = _source_geometry(robot, q, "collision")
    have = {lg.frame for lg in links}
    links += [lg for lg in _source_geometry(robot, q, "visual") if lg.frame not in have]
    return links + _bare_leg_frames(robot, q, {lg.frame for lg in links})


def _source_geometry(robot: RobotModel, q: np.ndarray, source: str) -> list[_LinkGeometry]:
    """The links' ``source`` ("collision" or "visual") geometry as MuJoCo reads it, else as
    Pinocchio reads it."""
    links = _mujoco_links_geometry(robot, q, source)
    return links or _pinocchio_links_geometry(robot, q, source)


def _mujoco_links_geometry(robot: RobotModel, q: np.ndarray, source: str) -> list[_LinkGeometry]:
    """The links' geometry in MuJoCo's model of the file (MuJoCo's bodies are the URDF's
    links; links welded to their parent are merged into it): a URDF's collision or visual
    elements, an MJCF's colliding or visual-only (contype = conaffinity = 0) geoms."""
    mujoco = _mujoco()

    visual = source == "visual"
    urdf = Path(robot.source or "").suffix.lower() == ".urdf"
    m = _geometry_model(robot, visual and urdf)
    if m is None:
        return []
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    out: dict[str, _LinkGeometry] = {}
    for g in range(m.ngeom):
        if not urdf and (m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0) != visual:
            continue  # an MJCF's geom of the other kind
        body = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, int(m.geom_bodyid[g]))
        if not body or not robot.model.existFrame(body, pin.FrameType.BODY):
            continue
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, m.geom_quat[g])
        local = _geom_points(m, g) @ R.reshape(3, 3).T + m.geom_pos[g]
        oMf = data.oMf[robot.model.getFrameId(body, pin.FrameType.BODY)]
        world = local @ oMf.rotation.T + oMf.translation
        lg = out.setdefault(body, _LinkGeometry(body, np.zeros((0, 3)), [], source))
        lg.points = np.r_[lg.points, world]
        lg.geoms.append((int(m.geom_type[g]), np.array(m.geom_size[g]), np.array(m.geom_pos[g])))
    return [lg for lg in out.values() if len(lg.points)]


def _pinocchio_links_geometry(robot: RobotModel, q: np.ndarray, source: str) -> list[_LinkGeometry]:
    """The links' collision or visual geometry as Pinocchio reads it (coal loads COLLADA
    meshes, which MuJoCo drops): the fallback of :func:`_source_geometry` (the contacts found
    from it are the simulator's geometry: a surface's box, a point's ball)."""
    mujoco = _mujoco()

    src = Path(robot.source) if robot.source else None
    if src is None or src.suffix.lower() != ".urdf":
        return []
    kind_of = {"collision": pin.GeometryType.COLLISION, "visual": pin.GeometryType.VISUAL}
    try:
        # package:// paths: the robot's folders, else every folder above the file
        dirs = robot.package_dirs or [str(d) for d in src.resolve().parents]
        gm = pin.buildGeomFromUrdf(robot.model, str(src), kind_of[source], package_dirs=dirs)
    except Exception:  # noqa: BLE001 - no geometry Pinocchio can read either
        return []
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    sphere = int(mujoco.mjtGeom.mjGEOM_SPHERE)
    out: dict[str, _LinkGeometry] = {}
    for o in gm.geometryObjects:
        geo = o.geometry
        if hasattr(geo, "vertices"):
            local, kind = np.asarray(geo.vertices(), float), -1
        elif type(geo).__name__ == "Sphere":
            local, kind = np.zeros((1, 3)) - [0, 0, geo.radius], sphere
        elif type(geo).__name__ == "Box":
            corners = [[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
            local, kind = np.array(corners) * np.asarray(geo.halfSide, float), -1
        else:
            continue
        world_of_joint = data.oMi[o.parentJoint] * o.placement
        frame = robot.model.frames[o.parentFrame].name
        world = local @ world_of_joint.rotation.T + world_of_joint.translation
        lg = out.setdefault(frame, _LinkGeometry(frame, np.zeros((0, 3)), [], source))
        lg.points = np.r_[lg.points, world]
        if kind == sphere:
            fMo = data.oMf[o.parentFrame].inverse() * world_of_joint
            lg.geoms.append((sphere, np.array([geo.radius, 0, 0]), fMo.translation.copy()))
    return [lg for lg in out.values() if len(lg.points)]


def _bare_leg_frames(
    robot: RobotModel, q: np.ndarray, with_geometry: set[str]
) -> list[_LinkGeometry]:
    """The body frames' origins at ``q`` (one point each, ``source`` "frame") of every branch
    at the base none of whose links has geometry (``with_geometry``): the documented default
    of a leg the file gives no geometry (:data:`GEOMETRY_SOURCES`)."""
    m = robot.model
    data = m.createData()
    pin.framesForwardKinematics(m, data, q)
    bodies = [f.name for f in m.frames if f.type == pin.FrameType.BODY]
    by_branch: dict[int, list[str]] = {}
    for name in bodies:
        branch, depth = _branch(robot, name)
        if depth > 0:
            by_branch.setdefault(branch, []).append(name)
    out = []
    for frames in by_branch.values():
        if with_geometry.isdisjoint(frames):
            for name in frames:
                p = data.oMf[m.getFrameId(name, pin.FrameType.BODY)].translation
                out.append(_LinkGeometry(name, p.reshape(1, 3).copy(), [], "frame"))
    return out


def _branch(robot: RobotModel, frame: str) -> tuple[int, int]:
    """(the joint of the frame's branch at the base, the joints between base and frame)."""
    m = robot.model
    root = 1 if robot.floating_base else 0
    j = m.frames[m.getFrameId(frame, pin.FrameType.BODY)].parentJoint
    if j <= root:
        return j, 0  # on the base itself
    depth = 1
    while m.parents[j] != root:
        j, depth = m.parents[j], depth + 1
    return j, depth


def find_feet(robot: RobotModel, q: np.ndarray) -> list[Foot]:
    """The feet at posture ``q`` (module docstring); ModelError when the robot has no
    geometry (collision, visual) and no legs, or no legs."""
    links = _links_geometry(robot, q)
    if not links:
        raise ModelError(
            f"{robot.name}: no geometry (collision or visual) MuJoCo or Pinocchio can read in "
            f"{robot.source} and no legs; the starter finds the feet from it (declare the "
            "contacts by hand, docs/scenarios.md)"
        )
    lowest = {lg.frame: float(lg.points[:, 2].min()) for lg in links}
    z_min = min(lowest.values())
    per_branch: dict[int, _LinkGeometry] = {}
    for lg in sorted(links, key=lambda lg: lowest[lg.frame]):
        if lowest[lg.frame] > z_min + FOOT_BAND_M:
            continue
        branch, depth = _branch(robot, lg.frame)
        if depth < MIN_LEG_JOINTS:
            raise ModelError(
                f"{robot.name}: its lowest link {lg.frame!r} hangs {depth} joint(s) below the "
                "base: not a legged robot (a drone or a wheeled base); the starter stands "
                "robots on legs"
            )
        per_branch.setdefault(branch, lg)
    if len(per_branch) < 2:
        raise ModelError(
            f"{robot.name}: one leg reaches the floor ({next(iter(per_branch.values())).frame}"
            "); the starter needs two feet or more (a hopper cannot stand)"
        )
    tol = FLAT_TOL_M if len(per_branch) >= 3 else BIPED_FLAT_TOL_M
    feet = [_foot(robot, lg, q, tol) for lg in per_branch.values()]
    return sorted(feet, key=lambda f: robot.model.getFrameId(f.frame, pin.FrameType.BODY))


def _foot(robot: RobotModel, lg: _LinkGeometry, q: np.ndarray, tol: float) -> Foot:
    """A surface or point contact for one foot link (module docstring), ``source`` its
    geometry's; a point found from visual geometry or a link frame is a ball of
    :data:`BALL_RADIUS_M` (the plant has no collision geometry of the link to touch with)."""
    foot = _foot_of(robot, lg, q, tol)
    foot.source = lg.source
    if foot.kind == "point" and foot.radius is None and lg.source != "collision":
        oMf = robot.placement_at(robot.model.getFrameId(lg.frame, pin.FrameType.BODY), q)
        # the ball's bottom at the point found: its centre one radius above, in the world
        foot.xyz = foot.xyz + oMf.rotation.T @ np.array([0.0, 0.0, BALL_RADIUS_M])
        foot.radius = BALL_RADIUS_M
    return foot


def _foot_of(robot: RobotModel, lg: _LinkGeometry, q: np.ndarray, tol: float) -> Foot:
    """:func:`_foot` before the geometry's source is taken into account."""
    mujoco = _mujoco()

    oMf = robot.placement_at(robot.model.getFrameId(lg.frame, pin.FrameType.BODY), q)
    R, t = oMf.rotation, oMf.translation
    yaw = float(np.arctan2(R[1, 0], R[0, 0]))
    Rz = pin.rpy.rpyToMatrix(0.0, 0.0, yaw)
    z = float(lg.points[:, 2].min())
    bottom = lg.points[lg.points[:, 2] <= z + tol]
    flat = (bottom - t) @ Rz  # world offsets in the foot's yaw axes
    lo, hi = flat[:, :2].min(axis=0), flat[:, :2].max(axis=0)
    size = hi - lo
    if (size >= MIN_SOLE_M).all():
        centre = t + Rz @ np.r_[0.5 * (lo + hi), 0.0]
        centre[2] = z
        Roff = R.T @ Rz  # the contact frame: z up, x along the foot's heading
        return Foot(
            lg.frame,
            "surface",
            R.T @ (centre - t),
            pin.rpy.matrixToRpy(Roff),
            half_lengths=(float(SOLE_FRACTION * size[0] / 2), float(SOLE_FRACTION * size[1] / 2)),
            box=(float(size[0]), float(size[1]), 0.02),
        )
    spheres = [(s, c) for k, s, c in lg.geoms if k == mujoco.mjtGeom.mjGEOM_SPHERE]
    if spheres:  # the lowest sphere is a ball foot
        s, c = min(spheres, key=lambda sc: float((R @ sc[1])[2] - sc[0][0]))
        if abs(float((R @ c + t)[2] - s[0]) - z) < FLAT_TOL_M:
            return Foot(lg.frame, "point", np.array(c), np.zeros(3), radius=float(s[0]))
    low = lg.points[int(np.argmin(lg.points[:, 2]))]
    return Foot(lg.frame, "point", R.T @ (low - t), np.zeros(3))


# ------------------------------------------------------------------------- posture
def flat_feet(robot: RobotModel, q: np.ndarray, feet: list[Foot], iters: int = 100) -> np.ndarray:
    """``q`` with the joints turned (base fixed, joints kept
    :data:`~mptc.starter_design.LIMIT_MARGIN` of their range inside their limits) so that
    all feet are at the height of the lowest one, their horizontal positions kept, and every
    sole (a surface foot, or any foot of a biped) has its orientation at the neutral posture
    (flat): damped least squares on the feet's errors."""
    model, data = robot.model, robot.model.createData()
    neutral = pin.neutral(model)
    neutral[: robot.n_base and 7] = q[: robot.n_base and 7]
    ids = [model.getFrameId(f.frame, pin.FrameType.BODY) for f in feet]
    pin.framesForwardKinematics(model, data, neutral)
    R_goal = [data.oMf[i].rotation.copy() for i in ids]
    pin.framesForwardKinematics(model, data, q)
    p_goal = [data.oMf[i].translation.copy() for i in ids]
    z = min(p[2] for p in p_goal)
    for p in p_goal:
        p[2] = z
    lo, hi = robot.position_lower, robot.position_upper
    ok = np.isfinite(lo) & np.isfinite(hi) & (hi > lo)
    lo_in, hi_in = lo + LIMIT_MARGIN * (hi - lo), hi - LIMIT_MARGIN * (hi - lo)
    x = q.copy()
    for _ in range(iters):
        pin.computeJointJacobians(model, data, x)
        pin.framesForwardKinematics(model, data, x)
        errs, jacs = [], []
        for f, i, R, p in zip(feet, ids, R_goal, p_goal, strict=True):
            M = data.oMf[i]
            J = pin.getFrameJacobian(model, data, i, pin.LOCAL_WORLD_ALIGNED)[:, robot.n_base :]
            six = f.kind == "surface" or len(feet) < 3  # a biped's soles must be flat
            errs.append(np.r_[p - M.translation, pin.log3(R @ M.rotation.T)][: 6 if six else 3])
            jacs.append(J[: 6 if six else 3])
        e, J = np.concatenate(errs), np.vstack(jacs)
        if np.abs(e).max() < 1e-5:
            break
        dx = J.T @ np.linalg.solve(J @ J.T + 1e-4 * np.eye(len(e)), e)
        joints = robot.joint_positions(x) + dx
        joints[ok] = np.clip(joints[ok], lo_in[ok], hi_in[ok])
        x = robot.integrate_joints(x, joints - robot.joint_positions(x))
    return x


#: [rad] a posture whose soles are tilted by more than this from flat is flattened by the
#: starter (:func:`flat_feet`); 0.1 deg is well below what the plant's sole box notices
MAX_SOLE_TILT = np.radians(0.1)


def sole_tilt(robot: RobotModel, q: np.ndarray, feet: list[Foot]) -> float:
    """[rad] the largest angle between a surface foot's orientation at ``q`` and at the
    neutral posture with the same base (flat, as :func:`flat_feet` makes it); 0 without
    surface feet."""
    model, data = robot.model, robot.model.createData()
    neutral = pin.neutral(model)
    neutral[: robot.n_base and 7] = q[: robot.n_base and 7]
    ids = [model.getFrameId(f.frame, pin.FrameType.BODY) for f in feet if f.kind == "surface"]
    pin.framesForwardKinematics(model, data, neutral)
    flat = [data.oMf[i].rotation.copy() for i in ids]
    pin.framesForwardKinematics(model, data, q)
    angles = [
        np.linalg.norm(pin.log3(R @ data.oMf[i].rotation.T)) for i, R in zip(ids, flat, strict=True)
    ]
    return float(max(angles, default=0.0))


def _check_stance(robot: RobotModel, feet: list[Foot]) -> list[Foot]:
    """``feet``, or ModelError when they cannot hold the robot still (two points)."""
    if len(feet) < 3 and all(f.kind == "point" for f in feet):
        bare = [f.frame for f in feet if f.source == "frame"]
        why = (
            f"; the file gives these links no geometry ({', '.join(bare)}: their frames were "
            "taken as point feet): declare the soles by hand (docs/scenarios.md, 'Contacts')"
            if bare
            else ""
        )
        raise ModelError(
            f"{robot.name}: {len(feet)} point feet ({', '.join(f.frame for f in feet)}): a "
            "robot on two points has no support area and cannot stand still (it must step)" + why
        )
    return feet


#: a file whose body frames span this many times more along the base's x or y axis than
#: along z is drawn with that axis up (human.urdf: y up, legs along -y), tried when no feet
#: are found with z up
UP_AXIS_RATIO = 1.5
#: roll-pitch-yaw [rad] turning each base axis, signed, to world z
_TO_Z_UP = {
    "+y": (np.pi / 2, 0.0, 0.0),
    "-y": (-np.pi / 2, 0.0, 0.0),
    "+x": (0.0, -np.pi / 2, 0.0),
    "-x": (0.0, np.pi / 2, 0.0),
}


def _other_up_axes(robot: RobotModel, q: np.ndarray) -> list[str]:
    """The signed base axes ("+y", ...) the file may be drawn with up (:data:`UP_AXIS_RATIO`),
    the one opposite its farther end (the legs) first."""
    m, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(m, data, q)
    base = data.oMi[1].inverse()
    pts = np.array([(base * f).translation for f in data.oMf])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    span = hi - lo
    out = []
    for k, axis in ((0, "x"), (1, "y")):
        if span[k] > UP_AXIS_RATIO * span[2]:
            legs_below = -lo[k] >= hi[k]  # the farther end from the base is down
            out += [f"+{axis}", f"-{axis}"] if legs_below else [f"-{axis}", f"+{axis}"]
    return out


def upright(robot: RobotModel, q: np.ndarray) -> tuple[np.ndarray, list[Foot], str | None]:
    """(posture, feet, up axis): the feet at ``q`` (z up), else, for a file drawn with another
    axis up (:func:`_other_up_axes`), ``q`` with its base turned to put that axis up and the
    feet found there (the axis, e.g. "+y"); the z-up error when no axis finds two legs."""
    try:
        return q, find_feet(robot, q), None
    except ModelError as z_up:
        for axis in _other_up_axes(robot, q):
            turned = q.copy()
            turned[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(*_TO_Z_UP[axis])).coeffs()
            try:
                return turned, find_feet(robot, turned), axis
            except ModelError:
                continue
        raise z_up


def _up_note(axis: str | None) -> str:
    """The posture note's words for a file drawn with ``axis`` up (nothing for z up)."""
    if axis is None:
        return ""
    return (
        f"; the file is drawn with {axis} up (its legs along {'-+'[axis[0] == '-']}{axis[1]}): "
        f"the base turned by base_rpy so that {axis} points up"
    )


def design_floating(robot: RobotModel, builtin: bool = False) -> FloatingDesign:
    """The posture, feet and contacts of a floating-base starter (module docstring); a
    ``builtin`` robot keeps its reference posture (it stands on the floor already)."""
    if builtin:
        feet = _check_stance(robot, find_feet(robot, robot.q_reference))
        note = f"the reference posture of the built-in {robot.name}"
        return FloatingDesign(
            robot.q_reference.copy(), None, None, {}, feet, _base_frame(robot), note
        )
    srdf = srdf_file(robot)
    found = srdf_posture(robot, srdf) if srdf is not None else None
    up: str | None = None
    if found is not None:
        name, q0 = found
        q0, feet, up = upright(robot, q0)
        note = f"the SRDF posture {name!r} of {srdf.name if srdf else ''}"
        reference: str | None = name
    elif (key := mjcf_keyframe(robot)) is not None:
        # the keyframe is the reference posture (robot.reference: keyframe NAME): the file
        # says where the robot stands, no joint offsets to copy into the scenario
        srdf, reference = None, f"{KEYFRAME}{key[0]}"
        q0 = key[1]
        feet = find_feet(robot, q0)
        note = f"the MJCF keyframe {key[0]!r} (robot.reference: keyframe {key[0]})"
    else:
        srdf, reference = None, None
        q_in, feet0, up = upright(robot, _inside_limits(robot, robot.q_reference))
        q0 = flat_feet(robot, q_in, feet0)
        feet = find_feet(robot, q0)
        note = (
            "no SRDF posture: the neutral posture inside the joint limits, legs turned so "
            "that the feet are flat and level (mptc.starter_floating.flat_feet)"
        )
    q_file = q0  # the file's posture (the scenario's reference posture when it has one)
    if reference is not None and (tilt := sole_tilt(robot, q0, feet)) > MAX_SOLE_TILT:
        # the file's posture stands on tilted soles (iCub's half_sitting: 3.6 deg): a sole
        # box on its edge holds almost no CoP, and the robot fell; turn the legs, keep the rest
        q0 = flat_feet(robot, q0, feet)
        feet = find_feet(robot, q0)
        note += (
            f", legs turned to make the feet flat and level (mptc.starter_floating.flat_feet): "
            f"soles tilted by {np.degrees(tilt):.1f} deg in the file's posture, "
            f"{np.degrees(sole_tilt(robot, q0, feet)):.1f} deg within the joint limits"
        )
    _check_stance(robot, feet)
    note += _up_note(up)
    rpy = None if up is None else np.array(_TO_Z_UP[up])
    ref = q_file if reference is not None else robot.q_reference
    dq = pin.difference(robot.model, ref, q0)[robot.n_base :]
    offsets = {j: float(x) for j, x in zip(robot.joint_names, dq, strict=True) if abs(x) > 1e-6}
    repair = needs_inertia_repair(robot)
    return FloatingDesign(
        q0, srdf, reference, offsets, feet, _base_frame(robot), note, repair, base_rpy=rpy
    )


def needs_inertia_repair(robot: RobotModel) -> bool:
    """True when the robot's file (a URDF) has link inertias that MuJoCo refuses and
    :func:`mptc.robot_files.physical_inertias` can repair (the starter then writes
    ``robot.repair_inertias: true``); False for a built-in, an MJCF or a physical file."""
    src = Path(robot.source) if robot.source else None
    if src is None or src.suffix.lower() != ".urdf" or not src.is_file():
        return False
    problems = inertial_problems(src, robot.floating_base)
    return any(p.repairable for p in problems) and all(p.repairable for p in problems)


def _base_frame(robot: RobotModel) -> str:
    """The root link's frame (the body frame of the free-flyer joint)."""
    m = robot.model
    bodies = [f for f in m.frames if f.parentJoint == 1 and f.type == pin.FrameType.BODY]
    return bodies[0].name if bodies else m.frames[1].name
