"""Section ``simulator``: the plant the controller runs against, Pinocchio forward dynamics
(fixed base) or MuJoCo (contacts with a floor). The simulator's robot is a copy of the
controller's model (the description is not parsed again, and no ``pin.Data`` is shared)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

from mptc.errors import ContactGeometryError, ScenarioError
from mptc.model import RobotModel
from mptc.scenarios import schema as S
from mptc.scenarios.build_contacts import contact_frame
from mptc.scenarios.common import at_key
from mptc.sim.pinocchio_sim import PinocchioSimulator

if TYPE_CHECKING:
    from mptc.sim.mujoco_sim import MujocoSimulator


#: [m] thickness of a surface contact's collision box when ``box`` is not given
SOLE_THICKNESS = 0.02


def contact_geometry(
    contacts: list[S.ContactSpec],
) -> tuple[dict[str, tuple[float, ...]], dict[str, float | None]]:
    """The MuJoCo geometry of the declared contacts: (sole boxes frame -> (lx, ly, lz, cx,
    cy) [m], ``box`` or the sole x :data:`SOLE_THICKNESS`; points frame -> ball radius [m]
    or None: the link's own geoms)."""
    boxes: dict[str, tuple[float, ...]] = {}
    points: dict[str, float | None] = {}
    for c in contacts:
        frame = contact_frame(c)
        if c.type == "point":
            points[frame] = c.radius
        elif c.box is not None:
            boxes[frame] = (*c.box.size, *c.box.center)
        else:
            boxes[frame] = (*c.sole(), SOLE_THICKNESS, 0.0, 0.0)
    return boxes, points


def build_simulator(
    spec: S.SimulatorSpec,
    model: RobotModel,
    file: str,
    contacts: list[S.ContactSpec] | None = None,
) -> PinocchioSimulator | MujocoSimulator:
    """The simulator of key ``simulator``, step ``dt`` [s]. The plant differs from ``model``
    by ``plant``: masses and rotational inertias scaled (``mass_scale``, ``inertia_scale``),
    joint friction (``viscous_friction`` [Nms/rad], ``coulomb_friction`` [Nm]); MuJoCo's
    floor by ``ground``; MuJoCo's contact geometry from ``contacts`` (:func:`contact_geometry`;
    a sole inside the foot or a point without geometry is a ScenarioError at that contact's
    key). A simulator that cannot be built is a ScenarioError at ``simulator``."""
    p = spec.plant
    with at_key(file, "simulator"):
        if spec.type == "mujoco":
            from mptc.sim.mujoco_sim import MujocoSimulator

            g = spec.ground
            ground: dict[str, Any] = {
                k: v
                for k, v in (("ground_stiffness", g.stiffness), ("ground_damping", g.damping))
                if v is not None
            }
            boxes, points = contact_geometry(contacts or [])
            # MuJoCo scales its own bodies; its Pinocchio robot maps names and indices only
            with contact_key(file, contacts or []):
                return MujocoSimulator(
                    model.copy(),
                    spec.dt,
                    spec.substeps,
                    friction=g.friction,
                    ground_solref=(g.timeconst, g.dampratio),
                    mass_scale=p.mass_scale,
                    inertia_scale=p.inertia_scale,
                    joint_damping=p.viscous_friction,
                    joint_frictionloss=p.coulomb_friction,
                    sole_boxes=boxes,
                    contact_points=points,
                    **ground,
                )
        scaled = p.mass_scale != 1.0 or p.inertia_scale not in (None, 1.0)
        plant = model.scaled(p.mass_scale, p.inertia_scale) if scaled else model.copy()
        return PinocchioSimulator(
            plant, spec.dt, spec.integrator, p.viscous_friction, p.coulomb_friction
        )


@contextmanager
def contact_key(file: str, contacts: list[S.ContactSpec]) -> Iterator[None]:
    """A ContactGeometryError of the block as a ScenarioError at its contact's key
    (``contacts[i].offset``, or ``.radius`` / ``.frame`` for a contact without offset)."""
    try:
        yield
    except ContactGeometryError as exc:
        i = next(i for i, c in enumerate(contacts) if contact_frame(c) == exc.frame)
        c = contacts[i]
        key = "offset" if c.offset is not None else ("radius" if c.type == "point" else "frame")
        raise ScenarioError(str(exc), file, f"contacts[{i}].{key}") from None
