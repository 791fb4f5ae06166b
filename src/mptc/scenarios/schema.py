"""The scenario file format (YAML), validated with pydantic: unknown keys are errors.

Every number of every section must be finite: NaN and inf are refused wherever a float is
accepted (``allow_inf_nan=False`` in :class:`Strict`, the base of every section; no key gives
inf a meaning). The range of a key that a constructor also takes (a contact's ``mu``, the
plant's ``torque_delay``, ...) is a :class:`mptc.reals.Real` that both use, so that the file
and the Python API accept the same values. Checks that span keys (duplicate names, a step
longer than the run, a push sweep's impulses) raise :class:`SpecError`, which names the key
it is about.

See ``docs/scenarios.md`` for every key with its unit and default; the built-in scenarios
in this folder are examples of the format.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, TypeVar

from mptc.extras import needs

with needs("cli"):
    from pydantic import (
        BaseModel,
        ConfigDict,
        Discriminator,
        Field,
        Tag,
        field_validator,
        model_validator,
    )

from mptc.reals import (
    ACTUATOR_BANDWIDTH,
    CONTACT_F_MAX,
    CONTACT_F_MIN,
    DAMPING,
    DAMPING_RATIO,
    DCM_GAIN,
    DURATION,
    FRICTION,
    ID_GAIN,
    LATERAL_STEP,
    LENGTH,
    MASS_SCALE,
    RAMP,
    SENSOR_NOISE,
    STEP_LENGTH,
    STEP_WIDTH,
    STIFFNESS,
    TIME_STEP,
    TORQUE_DELAY,
    GainRange,
    force_range_problem,
    gain_entries_problem,
)
from mptc.sim.interaction import geom_size_problem

Number = float
Vector = list[float]
# a gain: scalar, diagonal vector, or full matrix
Gain = float | list[float] | list[list[float]]
_G = TypeVar("_G", bound="Gain | None")


#: the most control ticks a run may have (duration / simulator.dt)
MAX_TICKS = 10**9
#: the most pushes ``random_pushes`` may make in one run (rate x its time span, on average):
#: each is an event checked at every tick, and a run needs far fewer to test robustness
MAX_RANDOM_PUSHES = 10_000


class SpecError(ValueError):
    """A value error of a validator that spans keys: ``key`` is the key path it is about,
    relative to the model that raised it (e.g. ``events[2].name``, ``simulator.dt``)."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(message)
        self.key = key
        self.message = message


class Strict(BaseModel):
    """Base of every section: unknown keys are errors, and so is a NaN or inf number."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


#: what an unset target is (``value``, ``offset``, ``rpy`` not given): the initial state for
#: the Cartesian and CoM tasks of a floating-base robot that initial_state places (q_offset,
#: on_ground), else the reference posture (issue 21 item 3)
UNSET_TARGET = "initial for a placed floating base's Cartesian / CoM tasks, else reference"


class ConstantRef(Strict):
    """x_ref = value. ``value`` may be "initial" (the initial state) or "reference" (the
    robot's reference posture); for joint tasks also a list of angles [rad]. Unset: see
    :data:`UNSET_TARGET`."""

    type: Literal["constant"] = "constant"
    value: Vector | Literal["initial", "reference"] | None = Field(None, description=UNSET_TARGET)
    offset: Vector | None = Field(None, description="added to value")


class MinJerkRef(Strict):
    """Minimum-jerk move from ``start`` to ``goal`` starting at ``t_start`` [s] for ``duration`` [s]."""

    type: Literal["min_jerk"]
    start: Vector | Literal["initial", "reference"] = "initial"
    goal: Vector
    goal_is_offset: bool = Field(False, description="goal is added to start")
    t_start: float = 0.0
    duration: float = DURATION.field()


class SineRef(Strict):
    """offset + amplitude sin(2 pi frequency t + phase); offset may be "initial"/"reference"
    (unset: :data:`UNSET_TARGET`)."""

    type: Literal["sine"]
    offset: Vector | Literal["initial", "reference"] | None = Field(None, description=UNSET_TARGET)
    amplitude: Vector | float
    frequency: Vector | float = Field(description="[Hz]")
    phase: Vector | float = 0.0
    ramp: float = RAMP.field(0.0, description="[s] fade the amplitude in (minimum jerk)")

    @field_validator("ramp")
    @classmethod
    def _ramp(cls, value: float) -> float:
        return RAMP.valid(value)  # 0 (none) or at least MIN_DURATION, as Sinusoid


VectorRef = Annotated[ConstantRef | MinJerkRef | SineRef, Field(discriminator="type")]


class OrientationRef(Strict):
    """R_ref = exp(axis angle(t)) R0, R0 from ``rpy`` [rad] (world) or "reference"/"initial"
    (unset: :data:`UNSET_TARGET`)."""

    rpy: Vector | Literal["initial", "reference"] | None = Field(None, description=UNSET_TARGET)
    rpy_offset: Vector | None = Field(None, description="applied in world axes after rpy")
    axis: Vector | None = None
    angle: VectorRef | None = None
    follow_heading: bool = Field(False, description="turn with the walking heading (mean foot yaw)")


class IdGains(Strict):
    kp: Gain
    kd: Gain

    @field_validator("kp", "kd")
    @classmethod
    def _positive(cls, value: Gain) -> Gain:
        # scalars and diagonals here; a full matrix is checked where the law is built
        return _gain_entries(value, ID_GAIN)


def _gain_entries(value: _G, gain: GainRange) -> _G:
    """``value`` when each entry of a scalar or diagonal gain is within the law's range
    (:func:`mptc.reals.gain_entries_problem`), else a ValueError."""
    problem = None if value is None else gain_entries_problem(value, gain)
    if problem is not None:
        raise ValueError(problem)
    return value


class TaskBase(Strict):
    name: str
    K: Gain = Field(description="stiffness [N/m] or [Nm/rad]")
    D: Gain | None = Field(None, description="damping [Ns/m] or [Nms/rad]")
    damping_ratio: float | None = DAMPING_RATIO.field(
        None,
        description="instead of D: D from K and the task inertia at the initial state "
        "(mptc.gains.damping_from_ratio; 1 = critically damped)",
    )
    weight: float = Field(1.0, gt=0, description="psi_k")
    law: Literal["mptc", "id"] = "mptc"
    id_gains: IdGains | None = None

    @field_validator("K")
    @classmethod
    def _stiffness(cls, value: Gain) -> Gain:
        return _gain_entries(value, STIFFNESS)

    @field_validator("D")
    @classmethod
    def _damping(cls, value: Gain | None) -> Gain | None:
        return _gain_entries(value, DAMPING)

    @model_validator(mode="after")
    def _one_damping(self) -> TaskBase:
        if (self.D is None) == (self.damping_ratio is None):
            raise SpecError(
                "D",
                "give exactly one of 'D' (damping) or 'damping_ratio' (on the command line, "
                "null the other: --set tasks.N.damping_ratio=null --set tasks.N.D=...)",
            )
        return self


class JointTaskSpec(TaskBase):
    type: Literal["joint"]
    joints: list[str] | Literal["all"]
    reference: VectorRef = Field(default_factory=ConstantRef)


class CartesianTaskSpec(TaskBase):
    type: Literal["cartesian"]
    frame: str
    axes: list[Literal["x", "y", "z", "rx", "ry", "rz"]] = ["x", "y", "z", "rx", "ry", "rz"]
    position: VectorRef = Field(default_factory=ConstantRef)
    orientation: OrientationRef = Field(default_factory=OrientationRef)


class CoMTaskSpec(TaskBase):
    type: Literal["com"]
    axes: list[Literal["x", "y", "z"]] = ["x", "y", "z"]
    reference: VectorRef = Field(default_factory=ConstantRef)


class DCMTaskSpec(TaskBase):
    """DCM tracking of the walking plan (needs ``walking``): commands the CoM acceleration of
    the DCM law r_vrp = r_vrp,ref + (1 + k_xi b)(xi - xi_ref) (use ``law: id``)."""

    type: Literal["dcm"]
    k_xi: float = DCM_GAIN.field(3.0, description="DCM error gain [1/s]")


class FootTaskSpec(TaskBase):
    """6-D task of a sole following the walking plan (foothold in stance, swing in the air)."""

    type: Literal["foot"]
    side: Literal["left", "right"]


class AngularMomentumTaskSpec(TaskBase):
    """Centroidal angular momentum regulation (x_err = 0; with law id: dL/dt = -kd L)."""

    type: Literal["angular_momentum"]


TaskSpec = Annotated[
    JointTaskSpec
    | CartesianTaskSpec
    | CoMTaskSpec
    | AngularMomentumTaskSpec
    | DCMTaskSpec
    | FootTaskSpec,
    Field(discriminator="type"),
]


class Placement(Strict):
    """A placement in a frame: translation ``xyz`` [m] and roll-pitch-yaw ``rpy`` [rad], both
    in the frame's axes (R = Rz(yaw) Ry(pitch) Rx(roll), as Pinocchio's ``rpyToMatrix``)."""

    xyz: Annotated[Vector, Field(min_length=3, max_length=3)] = [0.0, 0.0, 0.0]
    rpy: Annotated[Vector, Field(min_length=3, max_length=3)] = [0.0, 0.0, 0.0]


class ContactBox(Strict):
    """The simulator's collision box of a surface contact, in the contact frame: ``size``
    (length x, width y, thickness z) [m], bottom face in the contact plane, its centre at
    (``center``[0], ``center``[1]) [m] of the plane."""

    size: Annotated[Vector, Field(min_length=3, max_length=3)]
    center: Annotated[Vector, Field(min_length=2, max_length=2)] = [0.0, 0.0]

    @field_validator("size")
    @classmethod
    def _positive(cls, value: list[float]) -> list[float]:
        if any(LENGTH.problem(x) for x in value):
            raise ValueError(f"box size entries must be > 0 m, got {value}")
        return value


class ContactSpec(Strict):
    """A contact of the QP: a rectangular sole (surface, in the contact frame's axes, z the
    normal) or a point (force in world axes), at ``frame`` * ``offset``; with an offset the
    contact is a new frame of the model named ``name`` (default ``<frame>_contact``)."""

    name: str | None = None
    frame: str
    offset: Placement | None = Field(None, description="contact placement in the frame")
    type: Literal["surface", "point"] = "surface"
    length: float | None = LENGTH.field(None, description="sole length along the frame's x [m]")
    width: float | None = LENGTH.field(None, description="sole width along the frame's y [m]")
    half_lengths: Annotated[Vector, Field(min_length=2, max_length=2)] | None = Field(
        None, description="[m] half the sole's length and width (instead of length, width)"
    )
    box: ContactBox | None = Field(
        None, description="simulator collision box; default length x width x 0.02 m"
    )
    radius: float | None = Field(
        None, gt=0, description="[m] point contact: a ball foot of this radius centred there"
    )
    mu: float = FRICTION.field(0.7, description="friction coefficient of the linearised cone")
    f_min: float = CONTACT_F_MIN.field(5.0, description="minimum normal force when active [N]")
    f_max: float = CONTACT_F_MAX.field(5000.0, description="maximum normal force [N]")

    @model_validator(mode="after")
    def _shape(self) -> ContactSpec:
        if self.half_lengths is not None and any(LENGTH.problem(x) for x in self.half_lengths):
            raise SpecError("half_lengths", f"must be > 0 m, got {self.half_lengths}")
        problem = force_range_problem(self.f_min, self.f_max)
        if problem is not None:
            raise SpecError("f_max", problem)
        if self.type == "point":
            for key in ("length", "width", "half_lengths", "box"):
                if getattr(self, key) is not None:
                    raise SpecError(
                        key, f"a point contact has no {key!r} (a surface's key); give 'radius'"
                    )
            return self
        if self.radius is not None:
            raise SpecError("radius", "a surface contact has no 'radius' (a point's key)")
        sized = self.length is not None or self.width is not None
        if self.half_lengths is not None and sized:
            raise SpecError("half_lengths", "give either 'half_lengths' or 'length' and 'width'")
        if self.half_lengths is None and (self.length is None or self.width is None):
            raise SpecError(
                "length" if self.length is None else "width",
                "a surface contact needs 'length' and 'width' [m] (or 'half_lengths')",
            )
        return self

    def sole(self) -> tuple[float, float]:
        """(length, width) [m] of a surface contact's sole."""
        if self.half_lengths is not None:
            return 2.0 * self.half_lengths[0], 2.0 * self.half_lengths[1]
        assert self.length is not None and self.width is not None
        return self.length, self.width


class SolverSpec(Strict):
    """pinv (eq. 36, fully actuated only) or qp (eq. 50: contacts and torque limits)."""

    type: Literal["pinv", "qp"] | None = Field(
        None, description="default: qp when there are contacts"
    )
    backend: Literal["daqp", "proxqp"] = "daqp"
    rigid_contacts: bool = Field(
        False, description="add J_c qdd + Jdot_c v = 0 for active contacts"
    )
    torque_limits: bool = Field(
        True,
        description="keep the commanded torques within the model's effort limits (pinv: a QP "
        "with the same cost on the ticks where eq. 36 would leave them)",
    )
    joint_limits: bool = Field(
        True,
        description="acceleration bounds that keep joints inside their position and velocity "
        "limits (viability, Del Prete 2018), for the joints whose model has finite limits",
    )
    max_joint_acceleration: float | None = Field(
        None,
        gt=0,
        description="[rad/s^2] deceleration the joint-limit bounds count on; default "
        "0.5 tau_max / M_jj at the reference posture per joint",
    )
    warm_start: bool = Field(
        False, description="start daqp from the previous tick's active set (fewer iterations)"
    )


class VelocityJumpSpec(Strict):
    type: Literal["velocity_jump"]
    name: str
    at: float = Field(ge=0)
    task: str | None = None
    joints: list[str] | None = None
    delta: Vector = Field(description="[rad/s] per joint")

    @model_validator(mode="after")
    def _one_target(self) -> VelocityJumpSpec:
        if (self.task is None) == (self.joints is None):
            raise ValueError("give exactly one of 'task' or 'joints'")
        return self


class ReferenceChangeSpec(Strict):
    type: Literal["reference_change"]
    name: str
    at: float = Field(ge=0)
    task: str
    reference: VectorRef


class TorqueOffsetSpec(Strict):
    type: Literal["torque_offset"]
    name: str
    start: float = Field(ge=0)
    end: float
    tau: Vector = Field(description="[Nm] per actuated joint (tau_int of eq. 2)")


class FrameWindowSpec(Strict):
    """An event acting on a robot frame over [start, end) [s]."""

    name: str
    start: float = Field(ge=0)
    end: float
    frame: str


class ExternalWrenchSpec(FrameWindowSpec):
    type: Literal["external_wrench"]
    wrench: Vector = Field(description="[N, N, N, Nm, Nm, Nm] in world axes at the frame origin")


class GrabSpec(FrameWindowSpec):
    """A simulated person holding ``frame`` over [start, end): F = K_h (p_h(t) - p) - D_h v
    on the frame (world axes, no torque), p_h starting where the frame is at ``start`` and
    moving by ``pull`` [m] over ``pull_time`` [s] (minimum jerk), then held until ``end``
    (let go). MuJoCo only (:class:`mptc.sim.interaction.Grab`)."""

    type: Literal["grab"]
    stiffness: float | Vector = Field(description="K_h [N/m], > 0: scalar or per world axis")
    damping: float | Vector = Field(0.0, description="D_h [N s/m], >= 0: scalar or per axis")
    pull: Vector = Field(description="[m] the hand's displacement, world axes (3 entries)")
    pull_time: float = DURATION.field(0.5, description="[s] duration of the hand's move")


EventSpec = Annotated[
    VelocityJumpSpec | ReferenceChangeSpec | TorqueOffsetSpec | ExternalWrenchSpec | GrabSpec,
    Field(discriminator="type"),
]


NonNegative = Annotated[float, Field(ge=0)]
#: a value for every actuated joint, or {joint name: value} (0 for the joints not named)
PerJoint = NonNegative | dict[str, NonNegative]


class LinkErrorSpec(Strict):
    """Error of one link's own inertia (the plant only; see :mod:`mptc.sim.plant_errors`)."""

    mass_scale: float = Field(1.0, gt=0)
    com_offset: tuple[float, float, float] = Field(
        (0.0, 0.0, 0.0), description="[m] xyz in the link frame"
    )
    inertia_scale: float = Field(1.0, gt=0, description="rotational inertia about the CoM")


class PlantSpec(Strict):
    """Plant model error: the simulated robot differs from the controller's model."""

    mass_scale: float = MASS_SCALE.field(1.0)
    inertia_scale: float | None = MASS_SCALE.field(None, description="default: mass_scale")
    viscous_friction: PerJoint = Field(0.0, description="[Nms/rad]")
    coulomb_friction: PerJoint = Field(0.0, description="[Nm]")
    torque_delay: float = TORQUE_DELAY.field(0.0, description="[s] command -> applied torque")
    actuator_bandwidth: float | None = ACTUATOR_BANDWIDTH.field(
        None, description="[Hz] first-order lag of the applied torque; None: none"
    )
    torque_offset: float | dict[str, float] = Field(
        0.0, description="[Nm] added to the applied torque, every joint or per joint"
    )
    links: dict[str, LinkErrorSpec] = Field(
        default_factory=dict, description="link name -> error of its own inertia"
    )


class SensorNoiseSpec(Strict):
    """Gaussian noise on the state the controller sees (standard deviations; the simulator
    integrates the true state, the logs and metrics use it)."""

    q: float = SENSOR_NOISE.field(0.0, description="[rad] or [m] per joint coordinate")
    v: float = SENSOR_NOISE.field(0.0, description="[rad/s] or [m/s] per joint velocity")
    base_position: float = SENSOR_NOISE.field(0.0, description="[m] per axis")
    base_orientation: float = SENSOR_NOISE.field(
        0.0, description="[rad] per axis (rotation vector)"
    )
    base_velocity: float = SENSOR_NOISE.field(0.0, description="[m/s] per axis, linear")
    base_angular_velocity: float = SENSOR_NOISE.field(0.0, description="[rad/s] per axis")
    seed: int = Field(0, ge=0)


class GroundSpec(Strict):
    """MuJoCo floor contact. ``timeconst`` [s] and ``dampratio`` are MuJoCo's solref (a larger
    time constant is a softer ground); or the direct form ``stiffness``/``damping``
    (solref = (-stiffness, -damping)), which overrides them. ``friction``: sliding friction."""

    timeconst: float = Field(0.005, gt=0, description="[s] contact time constant (softness)")
    dampratio: float = Field(1.0, gt=0)
    stiffness: float | None = Field(None, gt=0)
    damping: float | None = Field(None, ge=0)
    friction: float = FRICTION.field(1.0)


def _three(key: str, value: list[float]) -> None:
    if len(value) != 3:
        raise SpecError(key, f"expected 3 numbers (x, y, z), got {len(value)}")


def _geom_shape(kind: str, size: list[float], pos: list[float]) -> None:
    """``size`` fits a geom of type ``kind`` (:func:`geom_size_problem`), ``pos`` has 3."""
    problem = geom_size_problem(kind, size)
    if problem is not None:
        raise SpecError("size", problem)
    _three("pos", pos)


class ObstacleSpec(Strict):
    """A static obstacle of the MuJoCo world (:class:`mptc.sim.mujoco_obstacles.Obstacle`):
    contact softness as for ``ground`` (``timeconst``/``dampratio``, or the direct
    ``stiffness``/``damping``, which override them)."""

    name: str
    type: Literal["box", "sphere", "capsule", "cylinder"] = "box"
    pos: Vector = Field(description="[m] centre in the world")
    size: Vector = Field(
        description="[m] box half-sizes (3); sphere radius (1); capsule / cylinder radius "
        "and half-length (2)"
    )
    rpy: Vector = Field([0.0, 0.0, 0.0], description="[rad] roll, pitch, yaw (world axes)")
    timeconst: float = Field(0.002, gt=0, description="[s] contact time constant (softness)")
    dampratio: float = Field(1.0, gt=0)
    stiffness: float | None = Field(None, gt=0, description="[N/m] direct solref form")
    damping: float | None = Field(None, ge=0, description="[N s/m] with stiffness")
    friction: float = FRICTION.field(0.5, description="sliding friction coefficient")

    @model_validator(mode="after")
    def _shape(self) -> ObstacleSpec:
        _geom_shape(self.type, self.size, self.pos)
        _three("rpy", self.rpy)
        if self.damping is not None and self.stiffness is None:
            raise SpecError("damping", "damping needs stiffness (the direct solref form)")
        return self


class RobotGeomSpec(Strict):
    """A collision geom fixed to the body ``frame`` moves with, centred at ``pos`` [m] in the
    frame's axes (for robots without collision meshes, or a tool tip)."""

    name: str
    frame: str
    type: Literal["sphere", "capsule", "box"] = "sphere"
    size: Vector = Field(description="[m] as for obstacles")
    pos: Vector = Field([0.0, 0.0, 0.0], description="[m] in the frame's axes")

    @model_validator(mode="after")
    def _shape(self) -> RobotGeomSpec:
        _geom_shape(self.type, self.size, self.pos)
        return self


class InteractionSpec(Strict):
    """The keys of ``simulator`` for interaction with the world (MuJoCo only)."""

    obstacles: list[ObstacleSpec] = []
    robot_geoms: list[RobotGeomSpec] = []

    @model_validator(mode="after")
    def _interaction(self) -> InteractionSpec:
        for section, items in (("obstacles", self.obstacles), ("robot_geoms", self.robot_geoms)):
            if items and getattr(self, "type", "mujoco") != "mujoco":
                raise SpecError(section, f"{section} need simulator.type: mujoco")
            names = [x.name for x in items]
            for i, n in enumerate(names):
                if n in names[:i]:
                    raise SpecError(
                        f"{section}[{i}].name",
                        f"duplicate name {n!r} (also {section}[{names.index(n)}])",
                    )
        return self


class SimulatorSpec(InteractionSpec):
    type: Literal["pinocchio", "mujoco"] = "pinocchio"
    dt: float = TIME_STEP.field(1e-3, description="[s]; the control period for mujoco")
    integrator: Literal["rk4", "semi_implicit_euler"] = "rk4"
    substeps: int = Field(1, ge=1, le=10000, description="MuJoCo steps per control period")
    plant: PlantSpec = Field(default_factory=PlantSpec)
    ground: GroundSpec = Field(default_factory=GroundSpec)
    sensor_noise: SensorNoiseSpec | None = None

    @model_validator(mode="after")
    def _ground_needs_mujoco(self) -> SimulatorSpec:
        if self.type == "pinocchio" and self.ground != GroundSpec():
            raise SpecError(
                "ground",
                "the Pinocchio simulator has no floor, so simulator.ground would have no "
                "effect; use simulator.type: mujoco or remove simulator.ground",
            )
        return self


class InitialState(Strict):
    q: Vector | Literal["reference"] = "reference"
    on_ground: bool = Field(
        False,
        description="floating base: move the base height so that the lowest contact (sole "
        "plane, ball bottom) touches z = 0",
    )
    q_offset: Vector | dict[str, float] | None = Field(None, description="[rad], per joint")
    v: Vector | None = None
    base_rpy: Annotated[Vector, Field(min_length=3, max_length=3)] | None = Field(
        None,
        description="[rad] floating base: its orientation (roll, pitch, yaw in world axes, "
        "R = Rz Ry Rx), set before on_ground (a file drawn with y up: [1.5708, 0, 0])",
    )


class DecouplingCheck(Strict):
    """Compare ``group``'s joints with a twin run without ``event`` over ``window`` [s]."""

    event: str
    group: str
    window: tuple[float, float]

    @field_validator("window")
    @classmethod
    def _window(cls, value: tuple[float, float]) -> tuple[float, float]:
        if not 0 <= value[0] < value[1]:
            raise ValueError(f"window must be [t0, t1] [s] with 0 <= t0 < t1, got {list(value)}")
        return value


class PushTest(Strict):
    """Push recovery sweep: per direction, one run per impulse (increasing) with a force of
    impulse/duration on ``frame`` along the direction (world axes) from ``at`` for
    ``duration`` [s], until the robot falls; the scenario reports the largest impulse [Ns]
    survived in every direction (``largest_survived_push_Ns``: the smallest of them)."""

    frame: str
    directions: list[Vector] = Field(min_length=1, description="world axes, normalised")
    at: float = Field(1.0, ge=0)
    duration: float = Field(0.1, gt=0)
    impulses: list[float] = Field(min_length=1, description="[Ns], > 0, strictly increasing")

    @field_validator("directions")
    @classmethod
    def _directions(cls, value: list[list[float]]) -> list[list[float]]:
        for i, d in enumerate(value):
            if len(d) != 3:
                raise ValueError(f"directions[{i}] must have 3 entries (x, y, z), got {len(d)}")
            if sum(x * x for x in d) < 1e-12:
                raise ValueError(f"directions[{i}] = {d} has no direction (zero length)")
        return value

    @field_validator("impulses")
    @classmethod
    def _impulses(cls, value: list[float]) -> list[float]:
        if value[0] <= 0:
            raise ValueError(f"impulses must be > 0 [Ns], got {value[0]}")
        for a, b in zip(value, value[1:], strict=False):
            if b <= a:
                raise ValueError(
                    f"impulses must be strictly increasing (the sweep stops at the first "
                    f"fall), got {a} then {b}"
                )
        return value


class RandomPushes(Strict):
    """Seeded random pushes: a Poisson process of ``rate`` pushes per second over
    [``start``, ``end``) [s]; each a horizontal force on ``frame`` (world axes, at its origin)
    of a magnitude uniform in ``force`` [N] and a direction uniform in the plane, for
    ``duration`` [s]. Built into ``external_wrench`` events ``random_push_<i>``."""

    frame: str
    rate: float = Field(gt=0, le=1000, description="[1/s] mean pushes per second")
    force: tuple[float, float] = Field(description="[N] magnitude range [min, max]")
    duration: float = Field(0.1, gt=0, description="[s] of each push")
    start: float = Field(0.0, ge=0, description="[s] first possible push")
    end: float | None = Field(None, gt=0, description="[s] default: the end of the run")
    seed: int = Field(0, ge=0)

    @field_validator("force")
    @classmethod
    def _force(cls, value: tuple[float, float]) -> tuple[float, float]:
        if not 0 <= value[0] <= value[1]:
            raise ValueError(f"force must be [min, max] [N] with 0 <= min <= max, got {value}")
        return value

    @model_validator(mode="after")
    def _interval(self) -> RandomPushes:
        if self.end is not None and self.end <= self.start:
            raise SpecError(
                "end",
                f"end = {self.end:g} s is not after start = {self.start:g} s: no push could "
                "happen; give end > start (or no end: the end of the run)",
            )
        return self


class WalkingStack(Strict):
    """``walking.stack``: the tasks of :mod:`mptc.walking.stack` are added to ``tasks``
    (DCM, angular momentum, torso, posture, both feet); a task of the file with one of their
    names replaces that one."""

    torso: str = Field(description="frame of the torso orientation task")


class WalkingSpec(Strict):
    """A walk: footsteps (Sec. V-B), contact schedule and DCM plan at constant CoM height.
    The keys are the keywords of :meth:`mptc.walking.walk.Walk.from_robot`, but ``stack``
    (the walking tasks, :mod:`mptc.walking.stack`)."""

    steps: int = Field(ge=1, le=10000, description="walking steps (a closing step is added)")
    step_length: float = STEP_LENGTH.field(0.15, description="[m] forward advance per step")
    step_width: float | None = STEP_WIDTH.field(
        None, description="[m] default: initial feet distance"
    )
    turn: float = Field(0.0, description="[rad] total yaw change of the walk")
    lateral: float = LATERAL_STEP.field(0.0, description="[m] sideways advance per step")
    first_side: Literal["left", "right"] | None = None
    t_ss: float = Field(0.8, gt=0, description="[s] single support")
    t_ds: float = Field(0.12, gt=0, description="[s] double support")
    t_init: float = Field(0.5, gt=0, description="[s] initial double support")
    t_final: float = Field(1.0, gt=0, description="[s] final double support")
    apex_height: float = Field(0.05, gt=0, description="[m] swing foot clearance")
    z0: float | None = Field(None, gt=0, description="[m] CoM height; default: initial")
    contact_ramp: float = Field(0.04, gt=0, description="[s] contact release/activation ramps")
    left_foot: str = "left_sole_link"
    right_foot: str = "right_sole_link"
    stack: WalkingStack | None = Field(
        None, description="build the walking tasks (mptc.walking.stack); None: write them"
    )


class RobotFileSpec(Strict):
    """A robot file of the user: URDF or MJCF, ``file`` relative to the scenario file (or
    absolute, or ``example-robot-data/<path>`` under example-robot-data's robots folder)."""

    file: str
    base: Literal["fixed", "floating"] | None = Field(
        None, description="default: what the file says (an MJCF <freejoint>), else fixed"
    )
    srdf: str | None = Field(None, description="SRDF file with reference postures")
    reference: str | None = Field(
        None, description="name of the SRDF reference posture, or 'keyframe NAME' (MJCF)"
    )
    repair_inertias: bool = Field(
        False,
        description="make non-physical link inertias physical (URDF; MuJoCo refuses them)",
    )
    lock_joints: list[str] = Field(
        [],
        description="joints held fixed at the reference posture, in the controller's model "
        "and the MuJoCo plant (e.g. fingers that move no mass)",
    )

    @model_validator(mode="after")
    def _posture(self) -> RobotFileSpec:
        keyframe = self.reference is not None and self.reference.startswith("keyframe ")
        if self.srdf is not None and self.reference is None:
            raise SpecError("reference", "give both 'srdf' and 'reference' (the posture's name)")
        if self.reference is not None and self.srdf is None and not keyframe:
            raise SpecError(
                "srdf",
                "give both 'srdf' and 'reference' (the posture's name), or for an MJCF "
                "file reference: keyframe NAME",
            )
        return self


def _robot_form(value: object) -> str:
    return "str" if isinstance(value, str) else "RobotFileSpec"


#: key ``robot``: a built-in name or a path, or the mapping form (errors of the form given)
RobotKey = Annotated[
    Annotated[str, Tag("str")] | Annotated[RobotFileSpec, Tag("RobotFileSpec")],
    Discriminator(_robot_form),
]


class Scenario(Strict):
    name: str
    description: str = ""
    robot: RobotKey
    duration: float | None = Field(None, gt=0, description="[s]; default: the walk + 0.5 s")
    controller: Literal["mptc", "id", "pdplus"] | None = Field(
        None, description="override every task's law; None keeps each task's 'law'"
    )
    weighting: Literal["pwow", "identity", "acceleration"] = "pwow"
    granularity: Literal["tasks", "fully_coupled", "fully_decoupled"] = Field(
        "tasks",
        description="tasks: as written; fully_coupled: one task (FC-PTC); fully_decoupled: "
        "every row its own task (FD-PTC, Sec. IV-C)",
    )
    initial_state: InitialState = Field(default_factory=InitialState)
    simulator: SimulatorSpec = Field(default_factory=SimulatorSpec)
    tasks: list[TaskSpec] = Field(min_length=1)
    events: list[EventSpec] = []
    random_pushes: RandomPushes | None = None
    decoupling_checks: list[DecouplingCheck] = []
    contacts: list[ContactSpec] = []
    solver: SolverSpec = Field(default_factory=SolverSpec)
    push_test: PushTest | None = None
    fall_height: float | None = Field(
        None, gt=0, description="[m] base below this height = fallen (absolute)"
    )
    fall_drop: float | None = Field(
        None,
        gt=0,
        description="[m] base this far below its initial height = fallen; default (neither "
        "key): 0.4 x the initial base height",
    )
    walking: WalkingSpec | None = None

    @property
    def robot_label(self) -> str:
        """The robot as metrics.json and the CLI name it: the built-in name or path, or the
        ``file`` of the mapping form (a string, as JSON needs)."""
        return self.robot if isinstance(self.robot, str) else self.robot.file

    @model_validator(mode="before")
    @classmethod
    def _walking_stack(cls, raw: Any) -> Any:
        from mptc.walking.stack import with_walking_stack

        return with_walking_stack(raw)

    @model_validator(mode="after")
    def _duration(self) -> Scenario:
        if self.duration is None and self.walking is None:
            raise ValueError("'duration' is required (it defaults to the walk only with 'walking')")
        check_timing(self)
        return self

    @model_validator(mode="after")
    def _one_fall_key(self) -> Scenario:
        if self.fall_height is not None and self.fall_drop is not None:
            raise SpecError("fall_drop", "give either 'fall_height' or 'fall_drop', not both")
        return self

    @model_validator(mode="after")
    def _unique_names(self) -> Scenario:
        for section, items in (("tasks", self.tasks), ("events", self.events)):
            seen: dict[str, int] = {}
            for i, item in enumerate(items):
                if item.name in seen:
                    raise SpecError(
                        f"{section}[{i}].name",
                        f"duplicate name {item.name!r} (also {section}[{seen[item.name]}]); "
                        "names must be unique",
                    )
                seen[item.name] = i
        seen_c: dict[str, int] = {}
        for i, c in enumerate(self.contacts):
            if c.name is not None and c.name in seen_c:
                raise SpecError(
                    f"contacts[{i}].name",
                    f"duplicate name {c.name!r} (also contacts[{seen_c[c.name]}])",
                )
            if c.name is not None:
                seen_c[c.name] = i
        return self

    log_every: int = Field(1, ge=1, description="log every n-th step")


def check_random_pushes(spec: RandomPushes | None, duration: float) -> None:
    """At most :data:`MAX_RANDOM_PUSHES` pushes on average (``rate`` x the span of [start,
    end) within the run); a SpecError at ``random_pushes.rate`` otherwise, before any push
    is drawn."""
    if spec is None:
        return
    end = duration if spec.end is None else min(spec.end, duration)
    expected = spec.rate * max(end - spec.start, 0.0)
    if expected > MAX_RANDOM_PUSHES:
        raise SpecError(
            "random_pushes.rate",
            f"rate x time span = {spec.rate:g} /s x {end - spec.start:g} s = {expected:.3g} "
            f"pushes on average; at most {MAX_RANDOM_PUSHES} are allowed per run: lower "
            "rate, or shorten [start, end) or duration",
        )


def check_timing(scenario: Scenario) -> None:
    """A run has at least one and at most :data:`MAX_TICKS` control ticks (``duration`` /
    ``simulator.dt``), and a push test's push ends within it; raises SpecError naming the key
    to change. (Events after the end are allowed: a shortened run simply does not reach
    them.) ``duration`` None (a walk
    not yet planned) is checked once the loader knows it."""
    if scenario.duration is None:
        return
    dt, duration = scenario.simulator.dt, scenario.duration
    if dt > duration:
        raise SpecError(
            "simulator.dt",
            f"the step dt = {dt:g} s is longer than duration = {duration:g} s: the run would "
            "have no step; make simulator.dt smaller (e.g. 0.001)",
        )
    pt = scenario.push_test
    if pt is not None and pt.at + pt.duration > duration:
        raise SpecError(
            "push_test.at",
            f"the push over [{pt.at:g}, {pt.at + pt.duration:g}] s does not end before the run "
            f"does (duration = {duration:g} s): every impulse would count as survived",
        )
    check_random_pushes(scenario.random_pushes, duration)
    if duration / dt > MAX_TICKS:
        raise SpecError(
            "duration",
            f"duration / simulator.dt = {duration:g} / {dt:g} = {duration / dt:.3g} control "
            f"ticks; at most {MAX_TICKS:.0e} are allowed: shorten duration or make "
            "simulator.dt larger",
        )
