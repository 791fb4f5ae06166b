"""The resolved run specification: what :func:`mptc.scenarios.loader.build` makes of a
validated scenario file, and the only input of the run (:mod:`mptc.run`).

Every value here is resolved: defaults applied (a walk's duration, the fall height), names
turned into the objects they name (robot model, task stack, controller, simulator, event
schedule), key paths checked. The run loop, the recorders and the metrics read these typed
fields, never the schema (:mod:`mptc.scenarios.schema`), so a change of the file format
stops at the loader. This module must not import the schema (nor pydantic): the run does
not need the ``cli`` extra to read a spec.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from mptc.contacts import Contact
from mptc.controller import Controller
from mptc.errors import ConfigurationError
from mptc.model import RobotModel
from mptc.reals import SENSOR_NOISE
from mptc.sim.events import EventSchedule
from mptc.stack import TaskStack

if TYPE_CHECKING:
    from mptc.scenarios.schema import Scenario
    from mptc.sim.mujoco_sim import MujocoSimulator
    from mptc.sim.pinocchio_sim import PinocchioSimulator
    from mptc.walking.walk import Walk


@dataclass(frozen=True)
class SensorNoiseSettings:
    """Standard deviations of the noise on the state the controller sees (key
    ``simulator.sensor_noise``, :mod:`mptc.run.sensing`): ``q`` [rad or m] and ``v`` [rad/s or
    m/s] per joint, the base's position [m], orientation [rad], velocity [m/s] and angular
    velocity [rad/s] per axis; ``seed`` of the generator."""

    q: float = 0.0
    v: float = 0.0
    base_position: float = 0.0
    base_orientation: float = 0.0
    base_velocity: float = 0.0
    base_angular_velocity: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        # the ranges of the schema's simulator.sensor_noise keys (mptc.reals)
        for key in NOISE_KEYS:
            object.__setattr__(self, key, SENSOR_NOISE.check(getattr(self, key), f"{key} noise"))
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigurationError(
                f"sensor noise seed must be an integer >= 0, got {self.seed!r}"
            )


#: the standard deviations of :class:`SensorNoiseSettings`
NOISE_KEYS = (
    "q",
    "v",
    "base_position",
    "base_orientation",
    "base_velocity",
    "base_angular_velocity",
)


@dataclass(frozen=True)
class RunSettings:
    """How long and how finely one run goes, and what it is called in its outputs."""

    #: the scenario's ``name`` (metrics.json ``scenario``, progress bars, plot titles)
    name: str
    #: the robot as metrics.json names it (``Scenario.robot_label``)
    robot_label: str
    #: [s] of simulated time, resolved (a walk's default: the walk + 0.5 s)
    duration: float
    #: [s] the control period (``simulator.dt``)
    dt: float
    #: one log row every ``log_every`` control ticks
    log_every: int
    #: [m] a floating base below this height has fallen (0 for a fixed base: unused)
    fall_height: float
    #: noise on the sensed state, None for none
    sensor_noise: SensorNoiseSettings | None = None
    #: the plant: ``"pinocchio"`` or ``"mujoco"`` (``simulator.type``)
    simulator: str = "pinocchio"
    #: the sampled loop's integrator (a :data:`mptc.gains.STEP_MAPS` key): the Pinocchio
    #: simulator's ``simulator.integrator``, a zero-order hold for MuJoCo
    loop_integrator: str = "rk4"

    @property
    def n_steps(self) -> int:
        """The last control tick's index, round(duration / dt) (ticks 0 .. n_steps)."""
        return int(round(self.duration / self.dt))

    @property
    def log_dt(self) -> float:
        """[s] between two log rows."""
        return self.dt * self.log_every


@dataclass(frozen=True)
class DecouplingCheck:
    """Key ``decoupling_checks[i]``, resolved: compare the joints of task ``group`` with a twin
    run without ``event`` over ``window`` [s]; ``joints`` the group's joint names (patterns
    expanded), ``event_at`` [s] when the event starts."""

    event: str
    group: str
    window: tuple[float, float]
    joints: tuple[str, ...]
    event_at: float


@dataclass(frozen=True)
class PushTestSettings:
    """Key ``push_test``, resolved: per unit ``direction`` (world axes), one run per impulse
    [N s] of ``impulses`` (increasing) with a force of impulse / ``duration`` on ``frame``
    over [``at``, ``at`` + ``duration``) s, until the robot falls (:mod:`mptc.run.push`)."""

    frame: str
    at: float
    duration: float
    impulses: tuple[float, ...]
    #: unit vectors (3,)
    directions: tuple[tuple[float, float, float], ...]

    def force(self, impulse: float, direction: tuple[float, float, float]) -> np.ndarray:
        """[N] the force (3,) of a push of ``impulse`` [N s] along ``direction``."""
        return impulse / self.duration * np.asarray(direction, float)


@dataclass(frozen=True)
class RunSpec:
    """The objects of one run, built fresh by :func:`mptc.scenarios.loader.build` (twin runs
    share nothing). The run (:func:`mptc.run.loop.simulate`, the recorders, the metrics, the
    outputs) reads only these fields; ``scenario`` is the validated file as written, kept for
    the reports that echo it (:class:`mptc.run.outputs.RunResult`) and for tools that
    inspect a scenario (``mptc check``)."""

    file: str
    model: RobotModel
    stack: TaskStack
    #: a :class:`~mptc.controller.Controller` or its QP subclass
    controller: Controller
    #: the plant (:mod:`mptc.sim`; MuJoCo is imported only for a MuJoCo scenario)
    simulator: PinocchioSimulator | MujocoSimulator
    schedule: EventSchedule
    q0: np.ndarray
    v0: np.ndarray
    controller_kind: str
    weighting: str
    settings: RunSettings
    #: the validated file as written (reports only: the run does not read it)
    scenario: Scenario
    checks: tuple[DecouplingCheck, ...] = ()
    walk: Walk | None = None
    #: the contacts of the QP (key ``contacts``; on a walk they follow its schedule)
    contacts: tuple[Contact, ...] = ()
    #: tasks whose frame is a contact (walking foot tasks, Cartesian tasks on a contact
    #: frame): the contact holds them while active, so no per-task estimate is made
    contact_held_tasks: tuple[str, ...] = ()
    #: the push-recovery sweep (key ``push_test``), None for a single run
    push_test: PushTestSettings | None = None

    @property
    def fall_height(self) -> float:
        """[m] :attr:`RunSettings.fall_height` (kept: callers read ``built.fall_height``)."""
        return self.settings.fall_height


__all__ = [
    "DecouplingCheck",
    "PushTestSettings",
    "RunSettings",
    "RunSpec",
    "SensorNoiseSettings",
]
