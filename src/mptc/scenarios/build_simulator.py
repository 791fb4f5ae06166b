"""Section ``simulator``: the plant the controller runs against, Pinocchio forward dynamics
(fixed base) or MuJoCo (contacts with a floor). The simulator's robot is a copy of the
controller's model (the description is not parsed again, and no ``pin.Data`` is shared)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from mptc.model import RobotModel
from mptc.scenarios import schema as S
from mptc.scenarios.common import at_key
from mptc.sim.pinocchio_sim import PinocchioSimulator

if TYPE_CHECKING:
    from mptc.sim.mujoco_obstacles import Obstacle, RobotGeom
    from mptc.sim.mujoco_sim import MujocoSimulator


def build_simulator(
    spec: S.SimulatorSpec, model: RobotModel, file: str
) -> PinocchioSimulator | MujocoSimulator:
    """The simulator of key ``simulator``, step ``dt`` [s]. The plant differs from ``model``
    by ``plant``: masses and rotational inertias scaled (``mass_scale``, ``inertia_scale``),
    joint friction (``viscous_friction`` [Nms/rad], ``coulomb_friction`` [Nm]); MuJoCo's
    floor by ``ground``. A simulator that cannot be built is a ScenarioError at
    ``simulator``."""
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
            # MuJoCo scales its own bodies; its Pinocchio robot maps names and indices only
            obstacles, geoms = build_interaction(spec, model, file)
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
                obstacles=obstacles,
                robot_geoms=geoms,
                **ground,
            )
        scaled = p.mass_scale != 1.0 or p.inertia_scale not in (None, 1.0)
        plant = model.scaled(p.mass_scale, p.inertia_scale) if scaled else model.copy()
        return PinocchioSimulator(
            plant, spec.dt, spec.integrator, p.viscous_friction, p.coulomb_friction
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
