"""Section ``simulator``: the plant the controller runs against, Pinocchio forward dynamics
(fixed base) or MuJoCo (contacts with a floor). The simulator's robot is a copy of the
controller's model (the description is not parsed again, and no ``pin.Data`` is shared)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from mptc.errors import ContactGeometryError, ScenarioError
from mptc.model import RobotModel
from mptc.scenarios import schema as S
from mptc.scenarios.build_contacts import contact_frame
from mptc.scenarios.common import at_key
from mptc.sim.pinocchio_sim import PinocchioSimulator
from mptc.sim.plant_errors import LinkError, PlantErrors, joint_vector, link_inertia

if TYPE_CHECKING:
    from mptc.sim.mujoco_obstacles import Obstacle, RobotGeom
    from mptc.sim.mujoco_sim import MujocoSimulator


#: [m] thickness of a surface contact's collision box when ``box`` is not given
SOLE_THICKNESS = 0.02


@dataclass(frozen=True)
class ContactGeometry:
    """The MuJoCo collision geometry of the declared contacts (key ``contacts``), resolved:
    ``boxes`` sole frame -> (lx, ly, lz, cx, cy) [m]; ``points`` point frame -> ball radius
    [m] or None (the link's own geoms); ``keys`` frame -> the key a geometry error at that
    frame names (``contacts[i].offset``, ``.radius`` or ``.frame``)."""

    boxes: dict[str, tuple[float, ...]] = field(default_factory=dict)
    points: dict[str, float | None] = field(default_factory=dict)
    keys: dict[str, str] = field(default_factory=dict)


def contact_geometry(contacts: list[S.ContactSpec]) -> ContactGeometry:
    """The :class:`ContactGeometry` of key ``contacts``: a surface's ``box``, or its sole x
    :data:`SOLE_THICKNESS`; a point's ``radius``."""
    boxes: dict[str, tuple[float, ...]] = {}
    points: dict[str, float | None] = {}
    keys: dict[str, str] = {}
    for i, c in enumerate(contacts):
        frame = contact_frame(c)
        if c.type == "point":
            points[frame] = c.radius
        elif c.box is not None:
            boxes[frame] = (*c.box.size, *c.box.center)
        else:
            boxes[frame] = (*c.sole(), SOLE_THICKNESS, 0.0, 0.0)
        key = "offset" if c.offset is not None else ("radius" if c.type == "point" else "frame")
        keys.setdefault(frame, f"contacts[{i}].{key}")  # the first contact at that frame
    return ContactGeometry(boxes, points, keys)


def build_simulator(
    spec: S.SimulatorSpec,
    model: RobotModel,
    file: str,
    geometry: ContactGeometry | None = None,
) -> PinocchioSimulator | MujocoSimulator:
    """The simulator of key ``simulator``, step ``dt`` [s]. The plant differs from ``model``
    by ``plant``: masses and rotational inertias scaled (``mass_scale``, ``inertia_scale``),
    joint friction (``viscous_friction`` [Nms/rad], ``coulomb_friction`` [Nm], scalar or per
    joint), ``torque_delay`` [s], ``actuator_bandwidth`` [Hz], ``torque_offset`` [Nm] and
    per-link inertia errors (``links``) through :func:`plant_errors`; MuJoCo's floor by
    ``ground``; MuJoCo's contact geometry from ``geometry`` (:func:`contact_geometry`; a sole
    inside the foot or a point without geometry is a ScenarioError at that contact's key).
    A simulator that cannot be built is a ScenarioError at ``simulator``."""
    p = spec.plant
    errors = plant_errors(p, model, file)
    check_sensor_noise(spec.sensor_noise, model, file)
    viscous = p.viscous_friction if isinstance(p.viscous_friction, float) else 0.0
    coulomb = p.coulomb_friction if isinstance(p.coulomb_friction, float) else 0.0
    with at_key(file, "simulator"):
        if spec.type == "mujoco":
            from mptc.sim.mujoco_sim import MujocoSimulator

            g = spec.ground
            ground: dict[str, Any] = {
                k: v
                for k, v in (("ground_stiffness", g.stiffness), ("ground_damping", g.damping))
                if v is not None
            }
            geo = geometry or ContactGeometry()
            # MuJoCo scales its own bodies; its Pinocchio robot maps names and indices only
            obstacles, geoms = build_interaction(spec, model, file)
            with contact_key(file, geo):
                return MujocoSimulator(
                    model.copy(),
                    spec.dt,
                    spec.substeps,
                    friction=g.friction,
                    ground_solref=(g.timeconst, g.dampratio),
                    mass_scale=p.mass_scale,
                    inertia_scale=p.inertia_scale,
                    joint_damping=viscous,
                    joint_frictionloss=coulomb,
                    plant_errors=errors,
                    obstacles=obstacles,
                    robot_geoms=geoms,
                    sole_boxes=geo.boxes,
                    contact_points=geo.points,
                    **ground,
                )
        scaled = p.mass_scale != 1.0 or p.inertia_scale not in (None, 1.0)
        plant = model.scaled(p.mass_scale, p.inertia_scale) if scaled else model.copy()
        return PinocchioSimulator(
            plant, spec.dt, spec.integrator, viscous, coulomb, plant_errors=errors
        )


def plant_errors(p: S.PlantSpec, model: RobotModel, file: str) -> PlantErrors | None:
    """The :class:`PlantErrors` of ``simulator.plant`` (None when it has none beyond the
    global scales and scalar frictions, so that such runs take the plain path). Per-joint
    dicts name actuated joints (ScenarioError at the key listing the valid names otherwise);
    link names are checked by the simulator."""
    names = model.joint_names
    vectors: dict[str, np.ndarray | None] = {}
    for key in ("viscous_friction", "coulomb_friction", "torque_offset"):
        value = getattr(p, key)
        with at_key(file, f"simulator.plant.{key}"):
            if isinstance(value, dict):
                vectors[key] = joint_vector(value, names, f"simulator.plant.{key}")
            elif key == "torque_offset" and value != 0.0:
                vectors[key] = joint_vector(value, names, key)
            else:
                vectors[key] = None
    links = {
        name: LinkError(e.mass_scale, e.com_offset, e.inertia_scale) for name, e in p.links.items()
    }
    for name in links:
        with at_key(file, f"simulator.plant.links.{name}"):
            link_inertia(model.model, name)
    links = {k: v for k, v in links.items() if not v.is_zero}
    if (
        p.torque_delay == 0.0
        and p.actuator_bandwidth is None
        and not links
        and all(v is None for v in vectors.values())
    ):
        return None
    return PlantErrors(
        torque_delay=p.torque_delay,
        actuator_bandwidth=p.actuator_bandwidth,
        torque_offset=vectors["torque_offset"],
        viscous_friction=vectors["viscous_friction"],
        coulomb_friction=vectors["coulomb_friction"],
        links=links,
    )


def check_sensor_noise(spec: S.SensorNoiseSpec | None, model: RobotModel, file: str) -> None:
    """Base-state noise needs a floating base (ScenarioError at the key otherwise)."""
    if spec is None or model.floating_base:
        return
    for key in ("base_position", "base_orientation", "base_velocity", "base_angular_velocity"):
        if getattr(spec, key) != 0.0:
            raise ScenarioError(
                f"{model.name} has a fixed base: there is no base state to add noise to; "
                "remove the key or set it to 0",
                file,
                f"simulator.sensor_noise.{key}",
            )


def build_interaction(
    spec: S.SimulatorSpec, model: RobotModel, file: str
) -> tuple[list[Obstacle], list[RobotGeom]]:
    """Keys ``simulator.obstacles`` (solref from ``stiffness``/``damping`` [N/m, N s/m] when
    given, else ``timeconst`` [s] / ``dampratio``) and ``simulator.robot_geoms`` (each frame
    checked: an unknown one is a ScenarioError at ``simulator.robot_geoms[i].frame``)."""
    from mptc.sim.mujoco_obstacles import Obstacle, RobotGeom

    obstacles = []
    for i, o in enumerate(spec.obstacles):
        solref = (
            (-o.stiffness, -(o.damping or 0.0))
            if o.stiffness is not None
            else (o.timeconst, o.dampratio)
        )
        with at_key(file, f"simulator.obstacles[{i}]"):
            obstacles.append(
                Obstacle(
                    o.name, o.type, tuple(o.pos), tuple(o.size), tuple(o.rpy), solref, o.friction
                )
            )
    geoms = []
    for i, g in enumerate(spec.robot_geoms):
        with at_key(file, f"simulator.robot_geoms[{i}].frame"):
            model.frame_id(g.frame)
        with at_key(file, f"simulator.robot_geoms[{i}]"):
            geoms.append(RobotGeom(g.name, g.frame, g.type, tuple(g.size), tuple(g.pos)))
    return obstacles, geoms


@contextmanager
def contact_key(file: str, geometry: ContactGeometry) -> Iterator[None]:
    """A ContactGeometryError of the block as a ScenarioError at its contact's key
    (``contacts[i].offset``, or ``.radius`` / ``.frame`` for a contact without offset)."""
    try:
        yield
    except ContactGeometryError as exc:
        raise ScenarioError(str(exc), file, geometry.keys.get(exc.frame, "contacts")) from None
