"""The robot's shapes for a 3-D view, from Pinocchio's geometry model of its URDF / MJCF.

:func:`robot_geometry` reads the visual geometry of ``RobotModel.source`` (the collision
geometry when the file has no visuals) with Pinocchio (``buildGeomFromUrdf`` /
``buildGeomFromMJCF``, meshes loaded by Coal: any format it reads, STL, DAE, OBJ ...), with
``package://`` paths searched in ``RobotModel.package_dirs`` and example-robot-data's
``share/`` folder. Each shape is a :class:`Shape`: a triangle mesh (vertices in the shape's
frame, scale applied) or a primitive (box, sphere, cylinder, capsule), placed every tick by
``pin.updateGeometryPlacements``. When no shape can be read (no source file, a mesh not
found, a robot built in code), :class:`RobotGeometry` has none and ``note`` says why: a view
then draws the robot as a skeleton (lines between the joint origins, :meth:`skeleton`).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from mptc.errors import ModelError
from mptc.model import RobotModel

#: colour of shapes whose file gives none (RGBA 0-255)
DEFAULT_RGBA = (180, 180, 190, 255)


@dataclass
class Shape:
    """One geometry object: ``kind`` is "mesh", "box", "sphere", "cylinder" or "capsule".

    mesh: ``vertices`` (n, 3) [m] in the shape's frame, ``triangles`` (m, 3) indices;
    box: ``size`` = half extents (3,); sphere: (radius,); cylinder / capsule: (radius,
    half length) along the shape's z axis, centred on its origin."""

    name: str
    kind: str
    rgba: tuple[int, int, int, int]
    size: np.ndarray = field(default_factory=lambda: np.zeros(0))
    vertices: np.ndarray | None = None
    triangles: np.ndarray | None = None


@dataclass
class RobotGeometry:
    """The shapes of a robot and how to place them at a configuration."""

    model: RobotModel
    shapes: list[Shape]
    note: str = ""
    _gmodel: pin.GeometryModel | None = None
    _index: list[int] = field(default_factory=list)
    _data: pin.Data | None = None
    _gdata: pin.GeometryData | None = None

    def placements(self, q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """(position [m], rotation 3x3) in the world of every shape at configuration q."""
        if self._gmodel is None:
            return []
        m = self.model.model
        if self._data is None or self._gdata is None:
            self._data, self._gdata = m.createData(), self._gmodel.createData()
        data, gdata = self._data, self._gdata
        pin.updateGeometryPlacements(m, data, self._gmodel, gdata, q)  # forward kinematics too
        return [
            (gdata.oMg[i].translation.copy(), gdata.oMg[i].rotation.copy()) for i in self._index
        ]

    def skeleton(self, q: np.ndarray) -> np.ndarray:
        """(njoints - 1, 2, 3): a segment from each joint's parent joint origin to its own
        [m] (the universe's origin for the first joint), at configuration q."""
        m = self.model.model
        data = m.createData()
        pin.forwardKinematics(m, data, q)
        segs = [
            (data.oMi[m.parents[j]].translation, data.oMi[j].translation)
            for j in range(1, m.njoints)
        ]
        return np.array(segs, dtype=float).reshape(-1, 2, 3)


def _search_dirs(robot: RobotModel) -> list[str]:
    dirs = list(robot.package_dirs)
    try:
        from mptc.robots import robots_dir

        rd = robots_dir()
        dirs += [str(rd.parent.parent), str(rd.parent)]  # share/, share/example-robot-data/
    except ModelError:
        pass
    if robot.source:
        dirs.append(str(Path(robot.source).parent))
    return dirs


def _read(robot: RobotModel, kind: pin.GeometryType) -> pin.GeometryModel:
    src = Path(robot.source)
    if src.suffix.lower() == ".urdf":
        return pin.buildGeomFromUrdf(robot.model, str(src), kind, package_dirs=_search_dirs(robot))
    return pin.buildGeomFromMJCF(robot.model, str(src), kind)


def _shape(obj: pin.GeometryObject) -> Shape | None:
    geo = obj.geometry
    rgba_f = np.clip(np.asarray(obj.meshColor, float), 0.0, 1.0)
    rgba = (
        tuple(int(round(255 * c)) for c in rgba_f)
        if rgba_f.shape == (4,) and rgba_f[:3].any()
        else DEFAULT_RGBA
    )
    kind = type(geo).__name__
    if hasattr(geo, "vertices") and hasattr(geo, "num_tris"):  # BVH and convex meshes
        verts = np.array(geo.vertices(), dtype=float).reshape(-1, 3)
        tris = np.array(
            [[t[0], t[1], t[2]] for t in (geo.tri_indices(i) for i in range(geo.num_tris))],
            dtype=np.uint32,
        ).reshape(-1, 3)
        if len(verts) == 0 or len(tris) == 0:
            return None
        return Shape(obj.name, "mesh", rgba, vertices=verts, triangles=tris)  # type: ignore[arg-type]
    if kind == "Box":
        return Shape(obj.name, "box", rgba, size=np.asarray(geo.halfSide, float).copy())  # type: ignore[arg-type]
    if kind == "Sphere":
        return Shape(obj.name, "sphere", rgba, size=np.array([geo.radius]))  # type: ignore[arg-type]
    if kind in ("Cylinder", "Capsule"):
        return Shape(obj.name, kind.lower(), rgba, size=np.array([geo.radius, geo.halfLength]))  # type: ignore[arg-type]
    return None


def robot_geometry(robot: RobotModel) -> RobotGeometry:
    """The robot's visual shapes (collision shapes when it has no visuals); none, with a
    warning and ``note`` saying why, when they cannot be read (the view then shows a
    skeleton). Shapes of a type with no drawing here (height fields, planes ...) are left
    out and named in ``note``."""
    if not robot.source or not Path(robot.source).is_file():
        note = f"robot {robot.name!r} has no URDF/MJCF source file: drawn as a skeleton"
        return RobotGeometry(robot, [], note)
    gmodel, errors = None, []
    for kind in (pin.GeometryType.VISUAL, pin.GeometryType.COLLISION):
        try:
            gm = _read(robot, kind)
        except (ValueError, RuntimeError) as exc:  # a mesh not found, a file Pinocchio refuses
            errors.append(str(exc).splitlines()[0][:200])
            continue
        if gm.ngeoms:
            gmodel = gm
            break
    if gmodel is None:
        why = "; ".join(errors) or "the file has no visual or collision geometry"
        note = f"no shapes read from {robot.source} ({why}): drawn as a skeleton"
        warnings.warn(note, stacklevel=2)
        return RobotGeometry(robot, [], note)
    shapes, index, skipped = [], [], []
    for i, obj in enumerate(gmodel.geometryObjects):
        s = _shape(obj)
        if s is None:
            skipped.append(f"{obj.name} ({type(obj.geometry).__name__})")
            continue
        shapes.append(s)
        index.append(i)
    note = f"shapes not drawn: {', '.join(skipped)}" if skipped else ""
    return RobotGeometry(robot, shapes, note, gmodel, index)


__all__ = ["Shape", "RobotGeometry", "robot_geometry", "DEFAULT_RGBA"]
