"""A user's robot file checked before the work (issue 19 item 4, issue 21 item 4).

* :func:`check_robot_file`: the file exists, is a URDF or MJCF (a mesh file named as the
  robot gets its own message) and is at most :data:`MAX_FILE_BYTES` (a parser takes minutes
  on a file of hundreds of MB; no robot description comes near the cap).
* :func:`inertial_problems`: every ``<inertial>`` read as written: a mass that is not finite,
  negative or beyond :data:`MAX_LINK_MASS`, an inertia entry that is not finite or beyond
  :data:`MAX_LINK_INERTIA`, and (repairable) a rotational inertia that is not physical --
  a negative principal moment or one larger than the sum of the two others (the triangle
  inequality, which MuJoCo enforces and Pinocchio does not).
* :func:`checked_source`: the file to load: the file itself, or, with ``repair`` (the
  scenario key ``robot.repair_inertias``), a copy with physical inertias
  (:func:`physical_inertias`) in the cache folder, so that controller and plant read the
  same inertias.
* :func:`check_mass_matrix`: a model whose mass matrix is singular (a moving joint that
  carries no mass) is refused, naming the joints.
"""

from __future__ import annotations

import hashlib
import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from mptc.errors import ModelError

#: robot files larger than this [bytes] are refused (the largest URDF of example-robot-data
#: is ~0.3 MB; the parsers' time grows with the size)
MAX_FILE_BYTES = 50 * 1024 * 1024
#: file suffixes read as URDF or MJCF
ROBOT_SUFFIXES = (".urdf", ".xml", ".mjcf")
#: mesh files: a robot file references them, it is not one
MESH_SUFFIXES = (".stl", ".obj", ".dae", ".msh", ".ply", ".step", ".stp", ".glb", ".gltf")
#: a link heavier than this [kg] is a typo (the heaviest robots' links weigh ~100 kg)
MAX_LINK_MASS = 1e5
#: an inertia entry beyond this [kg m^2] is a typo
MAX_LINK_INERTIA = 1e5

REPAIR_HINT = (
    "set robot.repair_inertias: true (mptc then raises the two smaller principal moments "
    "just enough, the same for the controller's model and the MuJoCo plant), or fix the file"
)


def check_robot_file(path: Path) -> None:
    """ModelError unless ``path`` is an existing URDF / MJCF file of at most
    :data:`MAX_FILE_BYTES`, saying what to give instead."""
    if not path.is_file():
        raise ModelError(f"robot file {path} does not exist")
    suffix = path.suffix.lower()
    if suffix in MESH_SUFFIXES:
        raise ModelError(
            f"robot file {path} is a mesh ({suffix}), not a robot description: give the "
            "URDF (.urdf) or MJCF (.xml) file whose links or bodies use this mesh"
        )
    if suffix not in ROBOT_SUFFIXES:
        raise ModelError(f"robot file {path}: expected a .urdf or MJCF .xml / .mjcf file")
    size = path.stat().st_size
    if size > MAX_FILE_BYTES:
        raise ModelError(
            f"robot file {path} is {size / 2**20:.0f} MB, more than the {MAX_FILE_BYTES >> 20} "
            "MB mptc reads (a robot description is well under 1 MB): keep meshes in their own "
            "files and reference them from the URDF / MJCF"
        )


@dataclass(frozen=True)
class InertialProblem:
    """One link's (URDF) or body's (MJCF) inertial that cannot be used as written."""

    link: str
    what: str
    #: True when :func:`physical_inertias` can make it physical (the rotational inertia)
    repairable: bool
    #: True when only MuJoCo refuses it (a non-physical rotational inertia: the Pinocchio
    #: model is then checked as a whole, :func:`check_mass_matrix`)
    mujoco_only: bool = False


def _number(el: ET.Element, key: str, default: str = "0") -> float:
    try:
        return float(el.get(key, default))
    except ValueError:
        return math.nan


def _mass_problem(mass: float) -> str | None:
    if not math.isfinite(mass) or mass < 0 or mass > MAX_LINK_MASS:
        return f"mass {mass:g} kg (a link mass is finite, >= 0 and at most {MAX_LINK_MASS:g} kg)"
    return None


def _inertia_problem(inertia: np.ndarray) -> tuple[str, bool, bool] | None:
    """(what is wrong, repairable, MuJoCo only) of a 3 x 3 rotational inertia [kg m^2], None
    when physical."""
    if not np.all(np.isfinite(inertia)) or np.abs(inertia).max() > MAX_LINK_INERTIA:
        entries = inertia[np.triu_indices(3)].tolist()
        return (
            f"inertia entries {entries} (finite, at most {MAX_LINK_INERTIA:g} kg m^2)",
            False,
            False,
        )
    w = np.linalg.eigvalsh(inertia)
    if _needs_floor(inertia, w) or w[2] - w[0] - w[1] > 0:
        moments = ", ".join(f"{x:.3g}" for x in w)
        why = (
            f"inertia not physical: principal moments {moments} kg m^2 (each >= 0, the "
            "largest at most the sum of the two others, which MuJoCo requires)"
        )
        return why, True, True
    return None


#: the smallest principal moment [kg m^2] of an inertia with products of inertia that
#: MuJoCo takes as positive (its eigenvalues must be > 0; 1e-20 values are rounding noise)
MIN_MOMENT = 1e-12


def _needs_floor(inertia: np.ndarray, w: np.ndarray) -> bool:
    """A negative principal moment, or a (near) zero one in a matrix with products of
    inertia (MuJoCo needs a full inertia's eigenvalues > 0; a diagonal one may have zeros)."""
    products = bool(np.any(inertia[np.triu_indices(3, 1)] != 0))
    return bool(w[0] < 0 or (products and w[0] < MIN_MOMENT))


def moving_links(root: ET.Element, floating: bool) -> set[str]:
    """The links of a URDF that MuJoCo gives degrees of freedom: children of non-fixed
    joints, and the root link of a floating base (MuJoCo needs their own inertia > 0)."""
    moving = {
        str(c.get("link"))
        for j in root.iter("joint")
        if j.get("type") != "fixed"
        for c in j.findall("child")
    }
    if floating:
        children = {str(c.get("link")) for j in root.iter("joint") for c in j.findall("child")}
        moving |= {str(lk.get("name")) for lk in root.iter("link")} - children
    return moving


def _urdf_problems(root: ET.Element, floating: bool) -> list[InertialProblem]:
    out = []
    moving = moving_links(root, floating)
    for link in root.iter("link"):
        name = str(link.get("name"))
        inertial = link.find("inertial")
        if inertial is None:
            continue
        mass_el = inertial.find("mass")
        mass = _number(mass_el, "value") if mass_el is not None else 0.0
        if mass_el is not None and (why := _mass_problem(mass)):
            out.append(InertialProblem(name, why, False))
            continue
        el = inertial.find("inertia")
        if el is None:
            continue
        xx, xy, xz, yy, yz, zz = (
            _number(el, k) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
        )
        inertia = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
        bad = _inertia_problem(inertia)
        if bad is not None:
            out.append(InertialProblem(name, *bad))
        elif name in moving and mass > 0 and np.linalg.eigvalsh(inertia)[0] < MIN_MOMENT:
            why = (
                "inertia of a moving link with a (near) zero principal moment (MuJoCo needs "
                f"them > 0 on a link with a joint; moments {np.linalg.eigvalsh(inertia)})"
            )
            out.append(InertialProblem(name, why, True, True))
    return out


def _mjcf_problems(root: ET.Element) -> list[InertialProblem]:
    out = []
    for body in root.iter("body"):
        name = str(body.get("name", "(unnamed body)"))
        for el in [*body.findall("inertial"), *body.findall("geom")]:
            if el.get("mass") is not None and (why := _mass_problem(_number(el, "mass"))):
                out.append(InertialProblem(name, why, False))
            for key in ("diaginertia", "fullinertia"):
                text = el.get(key)
                if text is None:
                    continue
                try:
                    vals = [float(x) for x in text.split()]
                except ValueError:
                    vals = [math.nan] * 3
                d = (vals + [0.0] * 6)[:6]
                inertia = (
                    np.diag(d[:3])
                    if key == "diaginertia"
                    else np.array([[d[0], d[3], d[4]], [d[3], d[1], d[5]], [d[4], d[5], d[2]]])
                )
                bad = _inertia_problem(inertia)
                if bad is not None:  # MJCF: Pinocchio reads the file itself, no copy
                    out.append(InertialProblem(name, bad[0], False, bad[2]))
    return out


def inertial_problems(path: Path, floating: bool = False) -> list[InertialProblem]:
    """The inertials of ``path`` (URDF links, MJCF bodies) that cannot be used as written
    (``floating``: the URDF's root link moves too)."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise ModelError(f"could not read robot file {path}: {exc}") from exc
    if path.suffix.lower() == ".urdf":
        return _urdf_problems(root, floating)
    return _mjcf_problems(root)


def physical_inertias(src: Path, dst: Path, moving: set[str] | None = None) -> list[str]:
    """Write ``src`` (a URDF) to ``dst`` with every link inertia made physical: principal
    moments A <= B <= C with C > A + B (the triangle inequality, which MuJoCo enforces and
    Pinocchio does not) get A and B raised by half the excess (and 1e-9 kg m^2), the
    principal axes kept; a negative moment (or a zero one with products of inertia, or on a
    link of ``moving`` with a mass, :func:`moving_links`) is first set to 1e-9 kg m^2. A
    moving link with a mass and no rotational inertia at all (a point mass: iCub's 1.3 kg head)
    gets that of a solid sphere of its mass and :data:`POINT_MASS_DENSITY` instead: with
    1e-9 kg m^2 the joints that turn it about axes through its centre (iCub's neck) made
    modes of ~1e-9 kg m^2, and the mass matrix cond ~1e9. Relative mesh paths are made
    absolute (the copy lives elsewhere). Returns the links changed."""
    tree = ET.parse(src)
    changed = []
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    where = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))
    for link in tree.getroot().iter("link"):
        el = link.find("inertial/inertia")
        if el is None:
            continue
        xx, xy, xz, yy, yz, zz = (float(el.get(n, "0")) for n in keys)
        inertia = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
        w, R = np.linalg.eigh(inertia)
        mass_el = link.find("inertial/mass")
        heavy = mass_el is not None and _number(mass_el, "value") > 0
        on_joint = heavy and str(link.get("name")) in (moving or set())
        point = on_joint and w[0] < MIN_MOMENT
        floor = _needs_floor(inertia, w) or point
        if on_joint and mass_el is not None and w[2] < MIN_MOMENT:  # a point mass: a sphere
            w = np.full(3, _sphere_moment(_number(mass_el, "value")))
        elif floor:
            w = np.maximum(w, 1e-9)
        excess = w[2] - w[0] - w[1]
        if excess <= 0 and not floor:
            continue
        if excess > 0:
            w[:2] += 0.5 * excess + 1e-9
        fixed = R @ np.diag(w) @ R.T
        for n, (i, j) in zip(keys, where, strict=True):
            el.set(n, repr(float(fixed[i, j])))
        changed.append(str(link.get("name")))
    for mesh in tree.getroot().iter("mesh"):
        name = mesh.get("filename", "")
        if name and "://" not in name and not Path(name).is_absolute():
            mesh.set("filename", str((src.parent / name).resolve()))
    tree.write(dst)
    return changed


#: [kg/m^3] the density of the sphere a point-mass link becomes (:func:`physical_inertias`):
#: water's, about a robot link's mean density (motors, shells and the air inside)
POINT_MASS_DENSITY = 1000.0


def _sphere_moment(mass: float) -> float:
    """The principal moment [kg m^2] of a solid sphere of ``mass`` [kg] and density
    :data:`POINT_MASS_DENSITY`: 2/5 m r^2 with r = (3 m / (4 pi rho))^(1/3)."""
    r = (3.0 * mass / (4.0 * math.pi * POINT_MASS_DENSITY)) ** (1.0 / 3.0)
    return 0.4 * mass * r * r


#: part of the repaired copies' names: a change of :func:`physical_inertias` makes new copies
REPAIR_VERSION = 5


def cache_dir() -> Path:
    """The user's cache folder (``MPTC_CACHE_DIR``, default ``~/.cache/mptc``; the temporary
    folder when that cannot be written), made if needed."""
    cache = Path(os.environ.get("MPTC_CACHE_DIR", Path.home() / ".cache" / "mptc"))
    try:
        cache.mkdir(parents=True, exist_ok=True)
    except OSError:  # a read-only home: the temporary folder
        import tempfile

        cache = Path(tempfile.gettempdir()) / "mptc-cache"
        cache.mkdir(parents=True, exist_ok=True)
    return cache


def physical_copy(src: Path, floating: bool = False) -> Path:
    """A copy of the URDF ``src`` with physical inertias (:func:`physical_inertias`) in
    :func:`cache_dir`, named by the source's path and content (made once, atomically)."""
    key = f"{REPAIR_VERSION}:{floating}:{src.resolve()}".encode() + src.read_bytes()
    digest = hashlib.sha256(key).hexdigest()[:12]
    dst = cache_dir() / f"{src.stem}_physical_{digest}.urdf"
    if not dst.is_file():
        tmp = dst.with_suffix(f".{os.getpid()}.tmp")
        physical_inertias(src, tmp, moving_links(ET.parse(src).getroot(), floating))
        tmp.replace(dst)
    return dst


def checked_source(
    path: Path, repair: bool = False, mujoco: bool = True, floating: bool = False
) -> tuple[Path, list[str]]:
    """(file to load, links repaired) for the robot file ``path``: ModelError naming the
    first link whose inertial cannot be used (without ``repair``, the message then names
    the ``robot.repair_inertias`` key; without ``mujoco``, physical rotational inertias,
    which only MuJoCo needs, are not asked for: MuJoCo's own error names the key later;
    ``floating``: the URDF's root link moves)."""
    check_robot_file(path)
    problems = inertial_problems(path, floating)
    problems = [p for p in problems if mujoco or repair or not p.mujoco_only]
    fatal = [p for p in problems if not p.repairable]
    fixable = [p for p in problems if p.repairable]
    if fatal or (fixable and not repair):
        p = (fatal or fixable)[0]
        more = f" ({len(problems) - 1} more like it)" if len(problems) > 1 else ""
        kind = "link" if path.suffix.lower() == ".urdf" else "body"
        fix = REPAIR_HINT if p.repairable else f"fix the <inertial> of {kind} {p.link!r}"
        if not p.repairable and p.mujoco_only:
            fix += " (MuJoCo refuses it; a Pinocchio simulator does not)"
        raise ModelError(f"robot file {path}: {kind} {p.link!r}: {p.what}{more}; {fix}")
    if not fixable:
        return path, []
    return physical_copy(path, floating), [p.link for p in fixable]


def massless_joints(
    model: pin.Model, q: np.ndarray, joint_names: list[str], first: int
) -> list[str]:
    """The joints (``joint_names``, velocity entries from ``first`` on) whose diagonal entry
    of the mass matrix at ``q`` is zero to round-off (1e-12 of the largest): they move no
    mass (the links they carry have no <inertial>)."""
    M = pin.crba(model, model.createData(), q)
    scale = max(float(np.abs(np.diag(M)).max()), 1e-300)
    return [n for i, n in enumerate(joint_names) if M[first + i, first + i] <= 1e-12 * scale]


def check_mass_matrix(model: pin.Model, q: np.ndarray, joint_names: list[str], first: int) -> None:
    """ModelError when the mass matrix at ``q`` is not positive definite, naming the joints
    (``joint_names``, velocity entries from ``first`` on) that move no mass and how to lock
    them (``robot.lock_joints``)."""
    M = pin.crba(model, model.createData(), q)
    M = np.triu(M) + np.triu(M, 1).T
    try:
        np.linalg.cholesky(M)
        return
    except np.linalg.LinAlgError:
        pass
    light = massless_joints(model, q, joint_names, first)
    which = f": joints {', '.join(light)} move no mass" if light else ""
    fix = (
        f"; lock them (scenario key robot.lock_joints: [{', '.join(light)}], or "
        "mptc.robots.lock(robot, [...])), or"
        if light
        else "; "
    )
    raise ModelError(
        f"the mass matrix of {model.name} is singular at its reference posture{which}{fix} give "
        "every moving link a mass and an inertia (<inertial>) in the robot file"
    )
