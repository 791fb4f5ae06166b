"""Read a robot's URDF / MJCF source into a ``mujoco.MjSpec`` (step 1 of
:func:`mptc.sim.mujoco_build.build_mjmodel`) and lock the joints the Pinocchio model has locked.

* URDF: visuals dropped (a file with no ``<collision>`` element at all: its visuals read as
  its collision geometry, so that a fall onto a knee or a hand touches the floor), collision
  mesh paths resolved (``package://`` through the example-robot-data folder,
  ``ROS_PACKAGE_PATH``, ``AMENT_PREFIX_PATH`` and the file's folder;
  COLLADA meshes converted to vertex-only OBJs, :mod:`mptc.sim.collada`; meshes not found or
  in a format MuJoCo cannot read are dropped and reported), and a
  ``<mujoco><compiler .../></mujoco>`` element keeping the inertials exactly as written.
* Locked joints (:meth:`RobotModel.reduced`): the body is welded to its parent at the locked
  value, recovered from the reduced Pinocchio model (:func:`locked_values`) unless given.
"""

from __future__ import annotations

import os
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from mptc.errors import MissingExtraError, ModelError
from mptc.extras import needs
from mptc.model import RobotModel

with needs("sim"):
    import mujoco

#: mesh file formats MuJoCo reads; collision meshes in others are dropped (and reported)
MESH_FORMATS = (".stl", ".obj", ".msh")

#: Name of the free joint added to the root body of a floating-base robot (as in Pinocchio).
FREE_JOINT_NAME = "root_joint"


def _resolve_mesh(filename: str, urdf_dir: Path, search: list[Path]) -> Path | None:
    if filename.startswith("package://"):
        rel = filename[len("package://") :]
        for root in search:
            p = root / rel
            if p.is_file():
                return p
        # package://<pkg>/rest with <pkg> unknown: try rest under each root
        parts = rel.split("/", 1)
        if len(parts) == 2:
            for root in search:
                p = root / parts[1]
                if p.is_file():
                    return p
        return None
    if filename.startswith("file://"):
        filename = filename[len("file://") :]
    p = Path(filename)
    if not p.is_absolute():
        p = urdf_dir / p
    return p if p.is_file() else None


def _urdf_text(
    path: Path,
    collision_meshes: bool,
    package_dirs: list[str] | None = None,
    visual: bool | None = None,
) -> tuple[str, list[str]]:
    """URDF text MuJoCo can compile: no visuals, collision mesh paths absolute (or dropped),
    and a ``<mujoco><compiler .../></mujoco>`` element with the settings of the module doc.
    ``visual``: each link's ``<visual>`` elements stand for its collision geometry where it
    has none MuJoCo can read (read the same way), and links that have one keep no geometry
    (the starter reads those from the collision model); None: visual only when the file has
    no ``<collision>`` element at all."""
    try:
        tree = ET.parse(path)
    except (ET.ParseError, OSError) as exc:
        raise ModelError(f"could not read URDF {path}: {exc}") from exc
    root = tree.getroot()
    if visual is None:  # a file drawn without collision geometry: its visuals stand for it
        visual = next(root.iter("collision"), None) is None
    search: list[Path] = [Path(d) for d in package_dirs or []]
    try:
        from mptc.robots import robots_dir

        rd = robots_dir()
        search += [rd.parent.parent, rd.parent, rd]  # share/, example-robot-data/, robots/
    except MissingExtraError:
        pass
    # ROS 1: package folders' parents; ROS 2: install prefixes, packages under <prefix>/share
    search += [Path(p) for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
    search += [
        Path(p) / "share" for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p
    ]
    search.append(path.parent)
    dropped: list[str] = []
    for link in root.iter("link"):
        visuals = link.findall("visual")
        for vis in visuals:
            link.remove(vis)
        dropped += _resolve_meshes(link, path, search, collision_meshes)
        if visual:  # a link's visuals for its geometry, where it has no usable collision one
            usable = link.findall("collision")
            for col in usable:
                link.remove(col)
            if not usable:
                for vis in visuals:  # the same origin and geometry as a collision element
                    ET.SubElement(link, "collision").extend(
                        e for e in vis if e.tag in ("origin", "geometry")
                    )
                dropped += _resolve_meshes(link, path, search, collision_meshes)
    for old in root.findall("mujoco"):
        root.remove(old)
    mj = ET.Element("mujoco")
    ET.SubElement(
        mj,
        "compiler",
        {
            "strippath": "false",
            "discardvisual": "true",
            "fusestatic": "false",
            "inertiafromgeom": "false",
            "balanceinertia": "false",
            "alignfree": "false",
            "angle": "radian",
        },
    )
    root.insert(0, mj)
    return ET.tostring(root, encoding="unicode"), dropped


def _resolve_meshes(
    link: ET.Element, path: Path, search: list[Path], collision_meshes: bool
) -> list[str]:
    """Make the mesh paths of ``link``'s collision elements absolute, dropping (and returning)
    those not found or in a format MuJoCo cannot read (all of them without
    ``collision_meshes``, then not returned)."""
    dropped = []
    for col in list(link.findall("collision")):
        mesh = col.find("geometry/mesh")
        if mesh is None:
            continue
        found = (
            _resolve_mesh(mesh.get("filename", ""), path.parent, search)
            if collision_meshes
            else None
        )
        if found is not None and found.suffix.lower() == ".dae":
            found = _collada(found, str(link.get("name")))
        if found is not None and found.suffix.lower() not in MESH_FORMATS:
            found = None  # a format MuJoCo has no decoder for
        if found is None:
            if collision_meshes:
                dropped.append(mesh.get("filename", ""))
            link.remove(col)
        else:
            mesh.set("filename", str(found))
    return dropped


def _collada(path: Path, link: str) -> Path | None:
    """A COLLADA mesh as a vertex-only OBJ MuJoCo reads (:mod:`mptc.sim.collada`, in the
    cache folder); None, with a warning naming the link, when it cannot be read."""
    from mptc.robot_files import cache_dir
    from mptc.sim.collada import as_obj

    obj = as_obj(path, cache_dir() / "meshes")
    if obj is None:
        warnings.warn(
            f"link {link!r}: collision mesh {path} (COLLADA) could not be read; the link "
            "has no collision geometry in MuJoCo (convert it to .stl or .obj)",
            stacklevel=4,
        )
    return obj


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, np.asarray(a, float), np.asarray(b, float))
    return out


def quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    out = np.zeros(3)
    mujoco.mju_rotVecQuat(out, np.asarray(v, float), np.asarray(q, float))
    return out


def joint_type_name(jnt) -> str:
    return str(jnt.type).rsplit(".", 1)[-1]


def _lock_joint(spec: mujoco.MjSpec, jnt, value: float) -> None:
    """Weld the joint's body to its parent at joint value ``value`` and delete the joint."""
    body = jnt.parent
    if joint_type_name(jnt) not in ("mjJNT_HINGE", "mjJNT_SLIDE"):
        raise ModelError(
            f"cannot lock MuJoCo joint {jnt.name!r} of type {jnt.type}: only hinge/slide"
        )
    axis = np.asarray(jnt.axis, float)
    axis = axis / np.linalg.norm(axis)
    p = np.asarray(jnt.pos, float)
    bq = np.asarray(body.quat, float)
    bq = bq / np.linalg.norm(bq)
    bp = np.asarray(body.pos, float)
    if joint_type_name(jnt) == "mjJNT_HINGE":
        ang = value - float(np.asarray(jnt.ref).ravel()[0]) if np.size(jnt.ref) else value
        dq = np.zeros(4)
        mujoco.mju_axisAngle2Quat(dq, axis, ang)
        dp = p - quat_rotate(dq, p)
    else:
        ang = value - float(np.asarray(jnt.ref).ravel()[0]) if np.size(jnt.ref) else value
        dq = np.array([1.0, 0.0, 0.0, 0.0])
        dp = ang * axis
    body.pos = bp + quat_rotate(bq, dp)
    body.quat = quat_mul(bq, dq)
    spec.delete(jnt)


def locked_values(robot: RobotModel, full: pin.Model) -> dict[str, float]:
    """Values at which ``robot`` (a reduced Pinocchio model) locks the joints of ``full``.

    For each joint of ``full`` not in ``robot`` the reduced model keeps a frame of the same name
    whose world placement at ``robot.q_reference`` fixes the joint value; solved joint by joint
    from the root outwards (Pinocchio's joint order is topological).
    """
    red = robot.model
    rdata = red.createData()
    pin.framesForwardKinematics(red, rdata, robot.q_reference)
    fdata = full.createData()
    q = pin.neutral(full)
    first = 2 if robot.floating_base else 1
    if robot.floating_base:
        q[:7] = robot.q_reference[:7]
    for jid in range(first, full.njoints):
        name = full.names[jid]
        if name in robot._joint_v_index:
            a, n = full.idx_qs[jid], full.nqs[jid]  # n = 2 for a continuous joint (cos, sin)
            b = robot.joint_q_index(name)
            q[a : a + n] = robot.q_reference[b : b + n]
    out: dict[str, float] = {}
    for jid in range(first, full.njoints):
        name = full.names[jid]
        if name in robot._joint_v_index:
            continue
        if full.nqs[jid] != 1 or full.nvs[jid] != 1:
            raise ModelError(f"{robot.name}: locked joint {name!r} is not a 1-DoF joint")
        if not red.existFrame(name):
            raise ModelError(
                f"{robot.name}: joint {name!r} of {robot.source} is neither in the model nor a "
                "locked-joint frame; pass locked_joints={name: value} to build_mjmodel"
            )
        iq = full.idx_qs[jid]
        pin.forwardKinematics(full, fdata, q)
        oMj0 = fdata.oMi[full.parents[jid]] * full.jointPlacements[jid]
        target = oMj0.actInv(rdata.oMf[red.getFrameId(name)])
        q1 = q.copy()
        q1[iq] = 1.0
        pin.forwardKinematics(full, fdata, q1)
        s = pin.log6(oMj0.actInv(fdata.oMi[jid])).vector  # motion for a unit joint value
        val = float(pin.log6(target).vector @ s / (s @ s))
        out[name] = val
        q[iq] = val
    return out


def parse_source(
    robot: RobotModel, collision_meshes: bool, visual: bool | None = None
) -> tuple[mujoco.MjSpec, Path, list[str]]:
    """(spec, source path, dropped mesh files) of ``robot.source`` (.urdf, or .xml / .mjcf),
    with inertials taken as written (no inertia from geoms for URDF, no balancing);
    ``visual``: a URDF's visual elements as its geometry (True), or its collision elements
    only (False); None (the plant): the visuals when the file has no collision element at
    all, so that a fall onto a link other than the feet is seen (:func:`_urdf_text`)."""
    src = Path(robot.source) if robot.source else None
    if src is None or not src.is_file():
        raise ModelError(
            f"{robot.name}: robot.source {robot.source!r} is not a URDF/MJCF file; the MuJoCo "
            "backend builds its plant from the robot's source file"
        )
    dropped: list[str] = []
    try:
        if is_urdf(src):
            text, dropped = _urdf_text(src, collision_meshes, robot.package_dirs, visual)
            spec = mujoco.MjSpec.from_string(text)
            spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
        elif src.suffix.lower() in (".xml", ".mjcf"):
            spec = mujoco.MjSpec.from_file(str(src))
        else:
            raise ModelError(f"{robot.name}: source {src} is neither .urdf nor .xml (MJCF)")
    except ValueError as exc:
        raise ModelError(f"MuJoCo could not parse {src}: {exc}") from exc
    spec.compiler.balanceinertia = False
    spec.compiler.alignfree = False
    return spec, src, dropped


def is_urdf(src: Path) -> bool:
    return src.suffix.lower() == ".urdf"


def lock_joints(
    spec: mujoco.MjSpec,
    robot: RobotModel,
    src: Path,
    had_free_joint: bool,
    locked_joints: dict[str, float] | None,
) -> dict[str, float]:
    """Weld every MuJoCo joint that ``robot`` does not have at its locked value (given in
    ``locked_joints`` or inferred from the reduced Pinocchio model); returns name -> value."""
    mj_joints = {j.name: j for j in spec.joints if joint_type_name(j) != "mjJNT_FREE"}
    missing = [n for n in robot.joint_names if n not in mj_joints]
    if missing:
        raise ModelError(
            f"{robot.name}: joints {missing} of the Pinocchio model are not in {src} "
            f"(MuJoCo joints: {sorted(mj_joints)})"
        )
    to_lock = [n for n in mj_joints if n not in robot._joint_v_index]
    if not to_lock:
        return {}
    locked: dict[str, float] = {}
    if locked_joints is not None:
        unknown = [n for n in locked_joints if n not in mj_joints]
        if unknown:
            raise ModelError(f"locked_joints {unknown} are not joints of {src}")
        locked = {n: float(locked_joints[n]) for n in to_lock if n in locked_joints}
    rest = [n for n in to_lock if n not in locked]
    if rest:
        inferred = locked_values(robot, _full_model(robot, src, had_free_joint))
        for n in rest:
            if n not in inferred:
                raise ModelError(
                    f"{robot.name}: cannot infer the locked value of joint {n!r}; "
                    "pass locked_joints={name: value}"
                )
            locked[n] = inferred[n]
    lock_set = set(to_lock)
    for eq in list(spec.equalities):  # e.g. URDF <mimic> couplings of a locked joint
        if eq.name1 in lock_set or eq.name2 in lock_set:
            spec.delete(eq)
    for n in to_lock:
        _lock_joint(spec, mj_joints[n], locked[n])
    return locked


def _full_model(robot: RobotModel, src: Path, had_free_joint: bool) -> pin.Model:
    """The Pinocchio model of the whole source file (no joint locked)."""
    if is_urdf(src):
        if robot.floating_base:
            return pin.buildModelFromUrdf(str(src), pin.JointModelFreeFlyer())
        return pin.buildModelFromUrdf(str(src))
    full = (
        pin.buildModelFromMJCF(str(src), pin.JointModelFreeFlyer(), FREE_JOINT_NAME)
        if (robot.floating_base and not had_free_joint)
        else pin.buildModelFromMJCF(str(src))
    )
    return full[0] if isinstance(full, tuple) else full  # Pinocchio 4 with a root joint


__all__ = [
    "FREE_JOINT_NAME",
    "parse_source",
    "is_urdf",
    "lock_joints",
    "locked_values",
    "joint_type_name",
    "quat_rotate",
]
