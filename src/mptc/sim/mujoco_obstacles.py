"""Static obstacles in the MuJoCo world, collision geoms declared on the robot, and the
contacts between them (used by :func:`mptc.sim.mujoco_build.build_mjmodel` and
:class:`mptc.sim.mujoco_sim.MujocoSimulator`).

* **Obstacles** (:class:`Obstacle`) are geoms of the world body named ``obstacle_<name>``:
  a box, sphere, capsule or cylinder at a world pose, with their own contact stiffness
  (MuJoCo ``solref``: ``(timeconst [s], dampratio)`` or the direct ``(-stiffness [N/m],
  -damping [N s/m])``) and friction. They carry ``priority`` 1, so MuJoCo uses their contact
  parameters, not the robot geom's, for every robot-obstacle contact. They collide with
  every robot collision geom (the robot's own collision meshes, the sole boxes and the
  :class:`RobotGeom` s), never with the floor or with each other.
* **Robot geoms** (:class:`RobotGeom`) are collision shapes added to the body a frame moves
  with, at an offset in that frame (e.g. a sphere at the tool tip of an arm whose
  description has no collision meshes).
* :func:`obstacle_contacts` reduces MuJoCo's contacts to what the interaction metrics need:
  per obstacle the total force the robot exerts on it, the sum of the normal forces, the
  number of contact points, and sum_c J_c^T f_c, from which the simulator takes the power
  f . v_c delivered to it (v_c the velocity of the robot's contact point; positive into the
  obstacle) over each MuJoCo step (:class:`ObstaclePeriod`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mptc.errors import ConfigurationError
from mptc.extras import needs
from mptc.reals import FRICTION
from mptc.sim.interaction import check_geom_size

with needs("sim"):
    import mujoco

#: prefix of the obstacle geoms' names
OBSTACLE_PREFIX = "obstacle_"

_GEOM_TYPES = {
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
    "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
}
# as the floor: obstacles have contype 1, conaffinity 0; robot geoms contype 0, conaffinity 1
_OBSTACLE_CONTYPE, _OBSTACLE_CONAFFINITY = 1, 0
_ROBOT_CONTYPE, _ROBOT_CONAFFINITY = 0, 1
#: MuJoCo solimp of obstacle contacts (the floor's: dmin, dmax, width [m], mid, power)
OBSTACLE_SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)


def _finite3(what: str, value: object, context: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,) or not np.isfinite(arr).all():
        raise ConfigurationError(f"{context}: {what} must be 3 finite numbers, got {value!r}")
    return arr


@dataclass(frozen=True)
class Obstacle:
    """A static obstacle: ``kind`` box | sphere | capsule | cylinder, ``size`` in MuJoCo's
    convention [m] (box half-sizes; sphere radius; capsule / cylinder radius and
    half-length along the local z), centre ``pos`` [m] and orientation ``rpy`` [rad] (roll,
    pitch, yaw about the world x, y, z) in the world; contact ``solref`` (MuJoCo's: positive
    entries = (timeconst [s], dampratio), negative = (-stiffness [N/m], -damping [N s/m]))
    and sliding ``friction``. Validated when made (ConfigurationError naming the obstacle)."""

    name: str
    kind: str
    pos: tuple[float, ...]  # 3 entries
    size: tuple[float, ...]
    rpy: tuple[float, ...] = (0.0, 0.0, 0.0)
    solref: tuple[float, float] = (0.002, 1.0)
    friction: float = 0.5

    def __post_init__(self) -> None:
        ctx = f"obstacle {self.name!r}"
        object.__setattr__(self, "size", check_geom_size(self.kind, self.size, ctx))
        object.__setattr__(self, "pos", tuple(_finite3("pos", self.pos, ctx)))
        object.__setattr__(self, "rpy", tuple(_finite3("rpy", self.rpy, ctx)))
        a, b = (float(x) for x in self.solref)
        if not (math.isfinite(a) and math.isfinite(b) and a != 0 and (a > 0) == (b >= 0)):
            raise ConfigurationError(
                f"{ctx}: solref must be (timeconst > 0, dampratio > 0) or "
                f"(-stiffness < 0, -damping <= 0), got {self.solref!r}"
            )
        object.__setattr__(self, "friction", FRICTION.check(self.friction, f"{ctx}: friction"))

    @property
    def geom_name(self) -> str:
        return OBSTACLE_PREFIX + self.name


@dataclass(frozen=True)
class RobotGeom:
    """A collision geom ``name`` (``kind`` sphere | capsule | box, ``size`` [m] as for
    :class:`Obstacle`) fixed to the body ``frame`` moves with, centred at ``pos`` [m] in the
    frame's axes (a capsule's axis along the frame's z)."""

    name: str
    frame: str
    kind: str = "sphere"
    size: tuple[float, ...] = (0.02,)
    pos: tuple[float, ...] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        ctx = f"robot geom {self.name!r}"
        object.__setattr__(self, "size", check_geom_size(self.kind, self.size, ctx))
        object.__setattr__(self, "pos", tuple(_finite3("pos", self.pos, ctx)))


def check_unique(obstacles: list[Obstacle], geoms: list[RobotGeom]) -> None:
    """Names must be unique among the obstacles and among the robot geoms."""
    for what, names in (("obstacle", [o.name for o in obstacles]), ("robot geom", [g.name for g in geoms])):  # fmt: skip
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ConfigurationError(f"duplicate {what} names {dup}; names must be unique")


def add_obstacles(spec: mujoco.MjSpec, obstacles: list[Obstacle]) -> None:
    """One world geom ``obstacle_<name>`` per obstacle (priority 1: its contact parameters
    are those of every robot contact with it)."""
    for o in obstacles:
        g = spec.worldbody.add_geom()
        g.name = o.geom_name
        g.type = _GEOM_TYPES[o.kind]
        size = np.zeros(3)
        size[: len(o.size)] = o.size
        g.size = size
        g.pos = np.array(o.pos)
        quat = np.zeros(4)
        mujoco.mju_euler2Quat(quat, np.array(o.rpy), "XYZ")  # extrinsic x, then y, then z
        g.quat = quat
        g.contype, g.conaffinity = _OBSTACLE_CONTYPE, _OBSTACLE_CONAFFINITY
        g.priority = 1
        g.condim = 3
        g.friction = np.array([o.friction, 0.005, 0.0001])
        g.solref = np.array(o.solref)
        g.solimp = np.array(OBSTACLE_SOLIMP)
        g.rgba = np.array([0.6, 0.6, 0.65, 0.5])


def add_robot_geom(
    spec: mujoco.MjSpec, geom: RobotGeom, body: str, pos: np.ndarray, quat: np.ndarray
) -> None:
    """``geom`` on MuJoCo body ``body``; (``pos``, ``quat`` w,x,y,z): the frame's placement in
    that body. Massless, so the dynamics stay Pinocchio's."""
    g = spec.body(body).add_geom()
    g.name = geom.name
    g.type = _GEOM_TYPES[geom.kind]
    size = np.zeros(3)
    size[: len(geom.size)] = geom.size
    g.size = size
    local = np.zeros(3)
    mujoco.mju_rotVecQuat(local, np.array(geom.pos, float), quat)
    g.pos = pos + local
    g.quat = quat
    g.contype, g.conaffinity = _ROBOT_CONTYPE, _ROBOT_CONAFFINITY
    g.condim = 3
    g.mass = 0.0
    g.density = 0.0
    g.rgba = np.array([0.9, 0.3, 0.2, 0.8])


@dataclass
class ObstacleSample:
    """The robot-obstacle contacts of one MuJoCo state (n obstacles, world axes)."""

    force: np.ndarray  # (n, 3) [N] total force of the robot on each obstacle
    normal_force: np.ndarray  # (n,) [N] sum of the contacts' normal forces
    points: np.ndarray  # (n,) number of contact points
    generalized_force: np.ndarray  # (n, nv): sum_c J_c^T f_c, so f_c . v_c = row . qvel


@dataclass
class ObstaclePeriod:
    """The robot-obstacle contacts of one control period of ``k`` MuJoCo steps (n
    obstacles): ``force``, ``normal_force``, ``points`` at its first step (the control
    tick's state); ``power`` (n,) [W] the mean over its steps of f . v_c (the energy
    delivered to each obstacle over the period / dt); ``peak_force`` [N] the largest total
    normal force of its steps; ``transitions`` the make / break changes of the total contact
    (normal force > :data:`~mptc.sim.interaction.CONTACT_FORCE_N`) at its steps, counted
    from the step before (the previous period's last)."""

    force: np.ndarray
    normal_force: np.ndarray
    points: np.ndarray
    power: np.ndarray
    peak_force: float
    transitions: int

    @classmethod
    def zeros(cls, n: int) -> ObstaclePeriod:
        return cls(np.zeros((n, 3)), np.zeros(n), np.zeros(n), np.zeros(n), 0.0, 0)

    @classmethod
    def start(cls, s: ObstacleSample, power: np.ndarray, changed: int) -> ObstaclePeriod:
        """A period from its first step ``s``; ``power`` [W] its share of the period's mean."""
        total = float(s.normal_force.sum())
        return cls(s.force, s.normal_force, s.points, power, total, changed)

    def add(self, s: ObstacleSample, power: np.ndarray, changed: int) -> None:
        """Add a later step ``s``; ``power`` [W] its share of the period's mean."""
        self.power = self.power + power
        self.peak_force = max(self.peak_force, float(s.normal_force.sum()))
        self.transitions += changed


def obstacle_contacts(
    m: mujoco.MjModel, d: mujoco.MjData, geom_obstacle: np.ndarray
) -> ObstacleSample:
    """Reduce ``d``'s contacts (after mj_forward: positions, frames and ``efc_force`` of one
    state) to an :class:`ObstacleSample`. ``geom_obstacle[g]``: the obstacle index of geom g,
    -1 for other geoms. The force f_c of one contact on the obstacle is mj_contactForce's in
    the contact frame (the force of geom1 on geom2; negated when the obstacle is geom1); J_c
    is the translational Jacobian of the robot body at the contact position, so that the
    power into obstacle k at a velocity qvel is ``generalized_force[k] @ qvel``."""
    n = int(geom_obstacle.max()) + 1 if len(geom_obstacle) else 0
    force, normal = np.zeros((n, 3)), np.zeros(n)
    points, gen = np.zeros(n), np.zeros((n, m.nv))
    buf = np.zeros(6)
    jacp = np.zeros((3, m.nv))
    for i in range(d.ncon):
        c = d.contact[i]
        k, robot_geom, sign = int(geom_obstacle[c.geom2]), c.geom1, 1.0
        if k < 0:
            k, robot_geom, sign = int(geom_obstacle[c.geom1]), c.geom2, -1.0
            if k < 0:
                continue
        mujoco.mj_contactForce(m, d, i, buf)
        f = sign * (c.frame.reshape(3, 3).T @ buf[:3])  # contact-frame rows -> world
        mujoco.mj_jac(m, d, jacp, None, c.pos, int(m.geom_bodyid[robot_geom]))
        force[k] += f
        normal[k] += abs(buf[0])
        points[k] += 1
        gen[k] += jacp.T @ f
    return ObstacleSample(force, normal, points, gen)


__all__ = [
    "OBSTACLE_PREFIX",
    "Obstacle",
    "RobotGeom",
    "ObstacleSample",
    "ObstaclePeriod",
    "add_obstacles",
    "add_robot_geom",
    "check_unique",
    "obstacle_contacts",
]
