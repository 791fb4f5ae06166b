"""The scenario file format (YAML), validated with pydantic: unknown keys are errors.

See ``docs/scenarios.md`` for every key with its unit and default; the built-in scenarios
in this folder are examples of the format.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

Number = float
Vector = list[float]
# a gain: scalar, diagonal vector, or full matrix
Gain = float | list[float] | list[list[float]]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class ConstantRef(Strict):
    """x_ref = value. ``value`` may be "initial" (the initial state) or "reference" (the
    robot's reference posture); for joint tasks also a list of angles [rad]."""

    type: Literal["constant"] = "constant"
    value: Vector | Literal["initial", "reference"] = "reference"
    offset: Vector | None = Field(None, description="added to value")


class MinJerkRef(Strict):
    """Minimum-jerk move from ``start`` to ``goal`` starting at ``t_start`` [s] for ``duration`` [s]."""

    type: Literal["min_jerk"]
    start: Vector | Literal["initial", "reference"] = "initial"
    goal: Vector
    goal_is_offset: bool = Field(False, description="goal is added to start")
    t_start: float = 0.0
    duration: float = Field(gt=0)


class SineRef(Strict):
    """offset + amplitude sin(2 pi frequency t + phase); offset may be "initial"/"reference"."""

    type: Literal["sine"]
    offset: Vector | Literal["initial", "reference"] = "reference"
    amplitude: Vector | float
    frequency: Vector | float = Field(description="[Hz]")
    phase: Vector | float = 0.0
    ramp: float = Field(0.0, ge=0, description="[s] fade the amplitude in (minimum jerk)")


VectorRef = Annotated[ConstantRef | MinJerkRef | SineRef, Field(discriminator="type")]


class OrientationRef(Strict):
    """R_ref = exp(axis angle(t)) R0, R0 from ``rpy`` [rad] (world) or "reference"/"initial"."""

    rpy: Vector | Literal["initial", "reference"] = "reference"
    rpy_offset: Vector | None = Field(None, description="applied in world axes after rpy")
    axis: Vector | None = None
    angle: VectorRef | None = None
    follow_heading: bool = Field(False, description="turn with the walking heading (mean foot yaw)")


class IdGains(Strict):
    kp: Gain
    kd: Gain


class TaskBase(Strict):
    name: str
    K: Gain = Field(description="stiffness [N/m] or [Nm/rad]")
    D: Gain = Field(description="damping [Ns/m] or [Nms/rad]")
    weight: float = Field(1.0, gt=0, description="psi_k")
    law: Literal["mptc", "id"] = "mptc"
    id_gains: IdGains | None = None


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
    k_xi: float = Field(3.0, gt=0, description="DCM error gain [1/s]")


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


class ContactSpec(Strict):
    """A contact of the QP: a rectangular sole (surface) or a point, in the frame's axes."""

    name: str | None = None
    frame: str
    type: Literal["surface", "point"] = "surface"
    length: float | None = Field(None, description="sole length along the frame's x [m]")
    width: float | None = Field(None, description="sole width along the frame's y [m]")
    mu: float = Field(0.7, description="friction coefficient of the linearised cone")
    f_min: float = Field(5.0, ge=0, description="minimum normal force when active [N]")
    f_max: float = Field(5000.0, description="maximum normal force [N]")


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


class ExternalWrenchSpec(Strict):
    type: Literal["external_wrench"]
    name: str
    start: float = Field(ge=0)
    end: float
    frame: str
    wrench: Vector = Field(description="[N, N, N, Nm, Nm, Nm] in world axes at the frame origin")


EventSpec = Annotated[
    VelocityJumpSpec | ReferenceChangeSpec | TorqueOffsetSpec | ExternalWrenchSpec,
    Field(discriminator="type"),
]


class PlantSpec(Strict):
    """Plant model error: the simulated robot differs from the controller's model."""

    mass_scale: float = Field(1.0, gt=0)
    inertia_scale: float | None = Field(None, gt=0, description="default: mass_scale")
    viscous_friction: float = Field(0.0, ge=0, description="[Nms/rad]")
    coulomb_friction: float = Field(0.0, ge=0, description="[Nm]")


class GroundSpec(Strict):
    """MuJoCo floor contact. ``timeconst`` [s] and ``dampratio`` are MuJoCo's solref (a larger
    time constant is a softer ground); or the direct form ``stiffness``/``damping``
    (solref = (-stiffness, -damping)), which overrides them. ``friction``: sliding friction."""

    timeconst: float = Field(0.005, gt=0, description="[s] contact time constant (softness)")
    dampratio: float = Field(1.0, gt=0)
    stiffness: float | None = Field(None, gt=0)
    damping: float | None = Field(None, ge=0)
    friction: float = Field(1.0, gt=0)


class SimulatorSpec(Strict):
    type: Literal["pinocchio", "mujoco"] = "pinocchio"
    dt: float = Field(1e-3, gt=0, description="[s]; the control period for mujoco")
    integrator: Literal["rk4", "semi_implicit_euler"] = "rk4"
    substeps: int = Field(1, ge=1, description="MuJoCo steps per control period")
    plant: PlantSpec = Field(default_factory=PlantSpec)
    ground: GroundSpec = Field(default_factory=GroundSpec)


class InitialState(Strict):
    q: Vector | Literal["reference"] = "reference"
    q_offset: Vector | dict[str, float] | None = Field(None, description="[rad], per joint")
    v: Vector | None = None


class DecouplingCheck(Strict):
    """Compare ``group``'s joints with a twin run without ``event`` over ``window`` [s]."""

    event: str
    group: str
    window: tuple[float, float]


class PushTest(Strict):
    """Push recovery sweep: per direction, one run per impulse (increasing) with a force of
    impulse/duration on ``frame`` along the direction (world axes) from ``at`` for
    ``duration`` [s], until the robot falls; the scenario reports the largest impulse [Ns]
    survived in every direction (``largest_survived_push_Ns``: the smallest of them)."""

    frame: str
    directions: list[Vector] = Field(min_length=1, description="world axes, normalised")
    at: float = Field(1.0, ge=0)
    duration: float = Field(0.1, gt=0)
    impulses: list[float] = Field(min_length=1, description="[Ns], increasing")


class WalkingSpec(Strict):
    """A walk: footsteps (Sec. V-B), contact schedule and DCM plan at constant CoM height.
    The keys are the keywords of :meth:`mptc.walking.walk.Walk.from_robot`."""

    steps: int = Field(ge=1, description="walking steps (a closing step is added)")
    step_length: float = Field(0.15, description="[m] forward advance per step")
    step_width: float | None = Field(None, gt=0, description="[m] default: initial feet distance")
    turn: float = Field(0.0, description="[rad] total yaw change of the walk")
    lateral: float = Field(0.0, description="[m] sideways advance per step")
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


class Scenario(Strict):
    name: str
    description: str = ""
    robot: str
    duration: float | None = Field(None, gt=0, description="[s]; default: the walk + 0.5 s")
    controller: Literal["mptc", "id", "pdplus"] | None = Field(
        None, description="override every task's law; None keeps each task's 'law'"
    )
    weighting: Literal["pwow", "identity", "acceleration"] = "pwow"
    initial_state: InitialState = Field(default_factory=InitialState)
    simulator: SimulatorSpec = Field(default_factory=SimulatorSpec)
    tasks: list[TaskSpec] = Field(min_length=1)
    events: list[EventSpec] = []
    decoupling_checks: list[DecouplingCheck] = []
    contacts: list[ContactSpec] = []
    solver: SolverSpec = Field(default_factory=SolverSpec)
    push_test: PushTest | None = None
    fall_height: float = Field(0.6, gt=0, description="[m] base below this height = fallen")
    walking: WalkingSpec | None = None

    @model_validator(mode="after")
    def _duration(self) -> Scenario:
        if self.duration is None and self.walking is None:
            raise ValueError("'duration' is required (it defaults to the walk only with 'walking')")
        return self

    log_every: int = Field(1, ge=1, description="log every n-th step")
