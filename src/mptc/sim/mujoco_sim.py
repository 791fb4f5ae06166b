"""Simulator 2: MuJoCo contact simulation with Pinocchio's state conventions.

The plant is built by :func:`mptc.sim.mujoco_build.build_mjmodel` from the robot's own
URDF/MJCF file; :class:`MujocoSimulator` speaks the controller's language only:

State conventions: see :mod:`mptc.sim.mujoco_convert` (Pinocchio's everywhere in this API).

Control: :meth:`MujocoSimulator.step` holds the actuated joint torques (``robot.joint_names``
order, clamped by MuJoCo to +-effort limit) for one control period ``dt`` made of
``n_substeps`` MuJoCo steps of ``dt / n_substeps``.

Forces reported after a step (contact wrenches, ``touching_floor``) are those MuJoCo computed
at the start of the last MuJoCo step (with RK4: at its last stage), whereas :meth:`acceleration`
is the acceleration at the state the controller saw, i.e. at the start of the *first* MuJoCo
step of the period (what the Lyapunov monitor needs, as with the Pinocchio simulator).

Perturbations: the windowed events of :mod:`mptc.sim.events` through :meth:`perturb`
(TorqueOffset: n_act entries, as in every simulator), and the persistent
:meth:`add_torque_offset` (joint torque offset) and :meth:`apply_wrench` (world-aligned wrench
at a body-fixed point, through ``xfrc_applied``) until cleared. Torque offsets are generalized
forces (``qfrc_applied``), not clamped by the motor limits.

Plant errors (``plant_errors``, :class:`~mptc.sim.plant_errors.PlantErrors`), the same as in
the Pinocchio simulator: per-link mass / CoM / inertia on ``body_mass`` / ``body_ipos`` /
``body_inertia``, per-joint friction added to ``dof_damping`` / ``dof_frictionloss`` (of a copy
of a prebuilt model), a torque delay (per control period) and actuator lag (per MuJoCo substep)
of :mod:`mptc.sim.actuators` before MuJoCo's clamp, and a constant torque offset with the other
offsets. The actuator memory is kept by a :meth:`reset` at the current time (a velocity jump
during a run) and cleared by any other reset.

Implements :class:`mptc.sim.base.Simulator` and :class:`mptc.sim.base.ContactSimulator`.
(~450 lines: one class whose perturbation and contact-wrench code is written for speed in the
closed loop, plain Python floats instead of small numpy arrays; splitting it would scatter
one simulator's state over several modules.)
"""

from __future__ import annotations

import copy
import math
from collections.abc import Iterable

import numpy as np

from mptc.errors import ConfigurationError, ModelError, UnknownFrameError, check_finite_vector
from mptc.extras import needs
from mptc.model import RobotModel
from mptc.reals import TIME_STEP
from mptc.sim.actuators import Actuators
from mptc.sim.base import StepClock
from mptc.sim.events import (
    ExternalWrench,
    Grab,
    TorqueOffset,
    Windowed,
    active,
    check_perturbations,
)
from mptc.sim.interaction import CONTACT_FORCE_N, GrabSample
from mptc.sim.mujoco_build import FREE_JOINT_NAME, MjBuildInfo, build_mjmodel, mj_body_name
from mptc.sim.mujoco_convert import (
    cross3,
    frame_in_body,
    index_map,
    mj_to_pin_acceleration,
    mj_to_pin_state,
    pin_to_mj_state,
    velocity_transform,
)
from mptc.sim.mujoco_obstacles import ObstaclePeriod, ObstacleSample, obstacle_contacts
from mptc.sim.plant_errors import PlantErrors, apply_link_errors_mj

with needs("sim"):
    import mujoco


# ---------------------------------------------------------------------------- simulator
class MujocoSimulator:
    """MuJoCo plant of ``robot`` with Pinocchio-convention state, torques and accelerations.

    Parameters
    ----------
    robot: the controller's :class:`RobotModel` (its ``source`` URDF/MJCF builds the plant).
    dt: control period [s] (one :meth:`step`); n_substeps: MuJoCo steps per control period
        (MuJoCo timestep = dt / n_substeps).
    model, info: a prebuilt ``(MjModel, MjBuildInfo)`` from :func:`build_mjmodel` (its
        timestep must equal dt / n_substeps); otherwise ``build_options`` go to
        :func:`build_mjmodel` (``sole_boxes``, ``friction``, ``ground_solref``,
        ``mass_scale``, ``integrator`` ...).
    """

    def __init__(
        self,
        robot: RobotModel,
        dt: float = 1e-3,
        n_substeps: int = 1,
        *,
        model: mujoco.MjModel | None = None,
        info: MjBuildInfo | None = None,
        plant_errors: PlantErrors | None = None,
        **build_options,
    ) -> None:
        TIME_STEP.check(dt, "MujocoSimulator: dt")
        if not (isinstance(n_substeps, (int, np.integer)) and n_substeps >= 1):
            raise ConfigurationError(
                f"MujocoSimulator: n_substeps must be an integer >= 1, got {n_substeps!r}"
            )
        self.robot = robot
        self.dt = float(dt)
        self.n_substeps = int(n_substeps)
        timestep = self.dt / self.n_substeps
        if model is None:
            if "timestep" in build_options:
                raise ConfigurationError("MujocoSimulator: give dt and n_substeps, not timestep")
            model, info = build_mjmodel(robot, timestep=timestep, **build_options)
        else:
            if build_options:
                raise ConfigurationError(
                    f"MujocoSimulator: build options {sorted(build_options)} need model=None"
                )
            if info is None:
                raise ConfigurationError(
                    "MujocoSimulator: a prebuilt model needs its MjBuildInfo (info=)"
                )
            if abs(model.opt.timestep - timestep) > 1e-12 * max(1.0, timestep):
                raise ConfigurationError(
                    f"MujocoSimulator: model timestep {model.opt.timestep} s != "
                    f"dt / n_substeps = {timestep} s"
                )
        errors = PlantErrors() if plant_errors is None else plant_errors
        self.imap = index_map(model, robot)
        self.n_act = robot.n_act
        if (
            errors.links
            or errors.viscous_friction is not None
            or (errors.coulomb_friction is not None)
        ):
            model = copy.deepcopy(model)  # a prebuilt model stays as it was
            self._apply_plant_errors(model, errors)
        self.model: mujoco.MjModel = model
        self.info: MjBuildInfo = info
        self.data = mujoco.MjData(model)
        if errors.links:
            mujoco.mj_setConst(model, self.data)  # subtree masses etc. of the changed bodies
        self.actuators = Actuators(
            self.dt, self.n_substeps, errors.torque_delay, errors.actuator_bandwidth
        )
        self._plant_offset: np.ndarray | None = None
        if errors.torque_offset is not None and np.any(errors.torque_offset):
            check_finite_vector(
                "torque_offset", errors.torque_offset, self.n_act, "MujocoSimulator"
            )
            self._plant_offset = np.asarray(errors.torque_offset, float)
        self._ctrl0: np.ndarray | None = None  # ctrl of the first substep (lagged actuators)
        self._act = np.asarray(info.actuator_ids, dtype=int)
        self._act_is_range = bool(np.array_equal(self._act, np.arange(model.nu)))
        self._floor = info.floor_geom
        self._sole_index = {f: i for i, f in enumerate(info.sole_frames)}
        self._geom_sole = np.full(model.ngeom, -1, dtype=int)
        for f, g in info.sole_geoms.items():
            self._geom_sole[g] = self._sole_index[f]
        for f, gs in info.contact_geoms.items():  # a point contact may own several geoms
            self._geom_sole[gs] = self._sole_index[f]
        self._sole_site_ids = np.array([info.sole_sites[f] for f in info.sole_frames], dtype=int)
        self._geom_sole_list = self._geom_sole.tolist()
        self._buf6 = np.zeros(6)
        self._rk4 = int(model.opt.integrator) == int(mujoco.mjtIntegrator.mjINT_RK4)
        self._geom_body_name = [
            mj_body_name(model, model.geom_bodyid[g]) for g in range(model.ngeom)
        ]
        self.sole_body_names = frozenset(
            mj_body_name(model, model.geom_bodyid[g]) for g in np.flatnonzero(self._geom_sole >= 0)
        )
        """Names of the MuJoCo bodies carrying the contacts' geoms (sole boxes, balls)."""
        # persistent perturbations set by the user
        self._tau_offset = np.zeros(self.n_act)
        self._wrenches: dict[tuple[int, tuple[float, ...]], tuple[np.ndarray, np.ndarray]] = {}
        self._anchors: dict[str, tuple[int, tuple[np.ndarray, np.ndarray]]] = {}
        # windowed perturbations (mptc.sim.events): see perturb()
        self.perturbations: list[Windowed] = []
        self._offsets: list[TorqueOffset] = []
        self._windowed_wrenches: list[ExternalWrench | Grab] = []
        # grabs: where the person took hold (world [m]) and the last control tick's sample
        self._grab_anchor: dict[str, np.ndarray] = {}
        self._grab_samples: dict[str, GrabSample] = {}
        self._jacp = np.zeros((3, model.nv))
        self.obstacle_names = list(info.obstacle_geoms)
        """Names of the static obstacles of the world (:mod:`mptc.sim.mujoco_obstacles`)."""
        self._geom_obstacle = np.full(model.ngeom, -1, dtype=int)
        for k, g in enumerate(info.obstacle_geoms.values()):
            self._geom_obstacle[g] = k
        self._clock = StepClock(self.dt)
        self._scratch: mujoco.MjData | None = None  # for applied_torque()
        self._xfrc0: np.ndarray | None = None  # xfrc_applied at the start of the last step
        self._qdd: np.ndarray | None = np.zeros(robot.nv)
        self._acc_state: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.reset(robot.q_reference, np.zeros(robot.nv))

    def _apply_plant_errors(self, model: mujoco.MjModel, errors: PlantErrors) -> None:
        """Per-joint friction (added to the built model's) and link errors, in place."""
        dofs = self.imap.dof_adr
        if errors.viscous_friction is not None:
            model.dof_damping[dofs] += np.asarray(errors.viscous_friction, float)
        if errors.coulomb_friction is not None:
            model.dof_frictionloss[dofs] += np.asarray(errors.coulomb_friction, float)
        if errors.links:
            names = [mj_body_name(model, b) for b in range(1, model.nbody)]
            apply_link_errors_mj(model, errors.links, names)

    # ------------------------------------------------------------------ state
    @property
    def time(self) -> float:
        """Simulated time [s], counted in control periods (:class:`~mptc.sim.base.StepClock`;
        ``data.time`` sums MuJoCo timesteps and drifts from it by round-off)."""
        return self._clock.time

    def reset(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> None:
        """Set the state from Pinocchio (q, v) at time ``t`` [s]; controls set to zero.

        User wrenches and torque offsets persist (clear them explicitly)."""
        q, v = self.robot.check_state(q, v)
        if t != self.time:
            self.actuators.clear()
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[:], d.qvel[:] = pin_to_mj_state(self.imap, q, v, m.qpos0)
        d.time = float(t)
        self._clock.reset(float(t))
        self._xfrc0 = None
        self._xfrc_dirty = False  # mj_resetData zeroed xfrc_applied
        self.diverged_at = None
        # a grab that has not begun at t takes hold again where the frame then is
        started = {e.name for e in self._windowed_wrenches if isinstance(e, Grab) and e.start < t}
        self._grab_anchor = {k: a for k, a in self._grab_anchor.items() if k in started}
        self._grab_samples = {}
        self._obstacle_period: ObstaclePeriod | None = None
        self._obstacle_touching = False  # a run starting in contact counts its first make
        mujoco.mj_forward(m, d)
        self._qdd = mj_to_pin_acceleration(self.imap, d.qpos, d.qvel, d.qacc)
        self._acc_state = None

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """Current (q, v) in Pinocchio's convention (new arrays)."""
        return mj_to_pin_state(self.imap, self.data.qpos, self.data.qvel)

    def acceleration(self) -> np.ndarray:
        """qdd [Pinocchio convention] at the state the last :meth:`step` started from, under the
        torques it applied (incl. contact and limit forces): what ``state()`` was before the step
        plus the applied torques produced. After :meth:`reset`: at zero control."""
        if self._qdd is None:  # mapped on demand: step() only keeps the MuJoCo arrays
            assert self._acc_state is not None
            self._qdd = mj_to_pin_acceleration(self.imap, *self._acc_state)
        return self._qdd.copy()

    # ------------------------------------------------------------------ perturbations
    def perturb(self, events: Iterable[Windowed]) -> None:
        """Apply these windowed events from now on, each over [start, end) of :attr:`time`:
        TorqueOffset (n_act, ``robot.joint_names`` order) as a generalized force,
        ExternalWrench in world axes at the origin of a body or frame, Grab (a person's
        spring-damper force, :meth:`Grab.force`, from the state of every MuJoCo step).
        Replaces the previous list. Raises ConfigurationError (wrong size) or
        UnknownFrameError."""
        checked = check_perturbations(events, self.n_act, "MujocoSimulator.perturb")
        for e in checked:
            if isinstance(e, ExternalWrench | Grab):
                self._anchor(e.frame)
        self.perturbations = checked
        self._offsets = [e for e in checked if isinstance(e, TorqueOffset)]
        self._windowed_wrenches = [e for e in checked if isinstance(e, ExternalWrench | Grab)]
        self._grab_anchor, self._grab_samples = {}, {}

    def add_torque_offset(self, tau: np.ndarray) -> None:
        """Add a joint torque offset tau_int [Nm] (n_act, ``robot.joint_names`` order), applied
        as a generalized force (not clamped by the motor limits) until cleared."""
        check_finite_vector("tau", tau, self.n_act, "MujocoSimulator.add_torque_offset")
        self._tau_offset = self._tau_offset + np.asarray(tau, float)

    def clear_torque_offset(self) -> None:
        self._tau_offset = np.zeros(self.n_act)

    def apply_wrench(
        self, name: str, wrench_world: np.ndarray, point: np.ndarray | None = None
    ) -> None:
        """Apply a wrench [f (N); torque (Nm)] in world axes at a point of body or frame ``name``
        (``point``: offset [m] in that frame's axes, default its origin), from now until
        :meth:`clear_wrenches`. The point moves with the body; the wrench stays world-aligned.
        Wrenches on the same point add up."""
        check_finite_vector("wrench_world", wrench_world, 6, "MujocoSimulator.apply_wrench")
        body, (p, R) = self._anchor(name)
        off = np.zeros(3) if point is None else np.asarray(point, float)
        check_finite_vector("point", off, 3, "MujocoSimulator.apply_wrench")
        local = p + R @ off
        key = (body, tuple(local.tolist()))
        w = np.asarray(wrench_world, float)
        prev = self._wrenches.get(key)
        self._wrenches[key] = (local, w.copy() if prev is None else prev[1] + w)

    def clear_wrenches(self) -> None:
        """Remove every wrench of :meth:`apply_wrench`."""
        self._wrenches.clear()
        self.data.xfrc_applied[:] = 0.0

    def _anchor(self, name: str) -> tuple[int, tuple[np.ndarray, np.ndarray]]:
        """(MuJoCo body id, (origin, axes) of ``name`` in that body's frame)."""
        hit = self._anchors.get(name)
        if hit is not None:
            return hit
        m = self.model
        bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
        if bid >= 0:
            hit = (bid, (np.zeros(3), np.eye(3)))
        else:
            if name not in self.robot.frame_names:
                bodies = [mj_body_name(m, i) for i in range(1, m.nbody)]
                raise UnknownFrameError(
                    name, set(bodies) | set(self.robot.frame_names), what="body or frame"
                )
            hit = self._frame_anchor(name)
        self._anchors[name] = hit
        return hit

    def _frame_anchor(self, name: str) -> tuple[int, tuple[np.ndarray, np.ndarray]]:
        robot, m = self.robot, self.model
        fr = robot.model.frames[robot.frame_id(name)]
        jid = fr.parentJoint
        if jid == 0:
            bid = 0
        elif robot.floating_base and jid == 1:
            bid = self.imap.root_body
        else:
            j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, robot.model.names[jid])
            if j < 0:
                raise ModelError(
                    f"frame {name!r}: its joint {robot.model.names[jid]!r} is not in the "
                    "MuJoCo model"
                )
            bid = int(m.jnt_bodyid[j])
        return bid, frame_in_body(m, self.imap, robot, name, bid)

    def _set_wrenches(self, t: float) -> None:
        """Fill xfrc_applied (world force and torque at each body's centre of mass)."""
        d = self.data
        windowed = [e for e in self._windowed_wrenches if active(e, t)]
        if not self._wrenches and not windowed:
            if self._xfrc_dirty:
                d.xfrc_applied[:] = 0.0
                self._xfrc_dirty = False
            return
        mujoco.mj_kinematics(self.model, d)  # current body poses
        d.xfrc_applied[:] = 0.0
        items = list(self._wrenches.items())
        grabbing = any(isinstance(e, Grab) for e in windowed)
        if grabbing:
            mujoco.mj_comPos(self.model, d)  # for the grabbed points' velocities (mj_jac)
        for e in windowed:
            body, (p, _) = self._anchor(e.frame)
            w = self._grab_wrench(e, t, body, p) if isinstance(e, Grab) else e.wrench
            items.append(((body, ()), (p, np.asarray(w, float))))
        for (body, _), (local, w) in items:
            R = d.xmat[body].reshape(3, 3)
            p_world = d.xpos[body] + R @ local
            f = w[:3]
            d.xfrc_applied[body, :3] += f
            d.xfrc_applied[body, 3:] += w[3:] + cross3(p_world - d.xipos[body], f)
        self._xfrc_dirty = True

    _xfrc_dirty = False

    def _grab_wrench(self, e: Grab, t: float, body: int, local: np.ndarray) -> np.ndarray:
        """The wrench [N, Nm] of grab ``e`` now: its force at the frame (``local`` in body
        ``body``) from the frame's position and velocity; the person takes hold where the
        frame is at their first step. Kept as the control tick's sample at its first step."""
        m, d = self.model, self.data
        p = d.xpos[body] + d.xmat[body].reshape(3, 3) @ local
        mujoco.mj_jac(m, d, self._jacp, None, p, body)
        v = self._jacp @ d.qvel
        anchor = self._grab_anchor.setdefault(e.name, p.copy())
        f = e.force(t, anchor, p, v)
        if t == self._clock.time:
            self._grab_samples[e.name] = GrabSample(t, f, e.hand(t, anchor), p, v)
        return np.concatenate([f, np.zeros(3)])

    # ------------------------------------------------------------------ stepping
    def step(self, tau_act: np.ndarray) -> None:
        """Advance one control period with the actuated joint torques ``tau_act`` [Nm]
        (``robot.joint_names`` order) held constant (MuJoCo clamps them to +-effort limit)."""
        tau = (
            tau_act
            if (type(tau_act) is np.ndarray and tau_act.dtype == np.float64)
            else np.asarray(tau_act, dtype=float)
        )
        if tau.shape != (self.n_act,) or not math.isfinite(float(tau.sum())):
            # raises StateError on a wrong size or NaN/inf entries (huge finite values pass:
            # MuJoCo clamps them to the motor limits)
            check_finite_vector("tau_act", tau, self.n_act, "MujocoSimulator.step")
        m, d, imap = self.model, self.data, self.imap
        acts = self.actuators
        lagged = acts.alpha is not None
        if not acts.ideal:
            acts.period(tau)
            tau = acts.substep()
        if self._act_is_range:
            d.ctrl[:] = tau
        else:
            d.ctrl[self._act] = tau
        self._ctrl0 = d.ctrl.copy() if lagged and self.n_substeps > 1 else None
        t = self._clock.time
        offset = self._tau_offset
        if self._plant_offset is not None:
            offset = offset + self._plant_offset
        if self._offsets:
            windowed = [e.tau for e in self._offsets if active(e, t)]
            if windowed:
                offset = offset + np.sum(windowed, axis=0)
        d.qfrc_applied[imap.dof_adr] = offset
        if self._wrenches or self._windowed_wrenches or self._xfrc_dirty:
            self._set_wrenches(t)
        self._xfrc0 = d.xfrc_applied.copy() if self._xfrc_dirty else None
        qpos0 = d.qpos.copy()
        qvel0 = d.qvel.copy()
        if self._rk4:
            # mj_step = forward + RK4, but leaves the last stage's qacc: keep the first one
            mujoco.mj_forward(m, d)
            qacc0 = d.qacc.copy()
            contacts = self._obstacle_contacts_now()
            mujoco.mj_RungeKutta(m, d, 4)
        else:
            mujoco.mj_step(m, d)  # Euler/implicit: d.qacc is the start state's acceleration
            qacc0 = d.qacc.copy()
            contacts = self._obstacle_contacts_now()  # d holds the start state's contacts
        if contacts is not None:
            self._add_obstacle_step(contacts, qvel0, first=True)
        self._acc_state = (qpos0, qvel0, qacc0)
        self._qdd = None
        for j in range(1, self.n_substeps):
            if lagged:
                d.ctrl[self._act] = acts.substep()
            if self._xfrc_dirty:
                self._set_wrenches(t + j * (self.dt / self.n_substeps))
            self._substep(m, d)
        self._clock.tick()
        if self.diverged_at is None and not (
            math.isfinite(float(d.qpos.sum())) and math.isfinite(float(d.qvel.sum()))
        ):
            self.diverged_at = t  # MuJoCo's auto-reset is off: NaN stays visible

    diverged_at: float | None = None
    """Start time [s] of the first step after which the state was NaN/inf (None: never).
    The state and :meth:`acceleration` are then NaN, as with the Pinocchio simulator."""

    def applied_torque(self) -> np.ndarray:
        """Generalized torque (nv, Pinocchio convention) [N, Nm] at the start of the last step:
        motor torques (after MuJoCo's clamp to the effort limits) + torque offsets + J^T w of
        the applied wrenches + MuJoCo's passive joint forces (``joint_damping``); not the
        contact, joint-limit and friction-loss constraint forces. ``tau_pin = X^T tau_mj``
        (:mod:`mptc.sim.mujoco_convert`). Computed on demand (one mj_forward on scratch data).
        """
        m = self.model
        if self._scratch is None:
            self._scratch = mujoco.MjData(m)
        s, d = self._scratch, self.data
        if self._acc_state is None:  # after reset: the current state, zero control
            qpos, qvel = d.qpos, d.qvel
            s.ctrl[:] = 0.0
            s.qfrc_applied[:] = 0.0
            s.xfrc_applied[:] = 0.0
        else:
            qpos, qvel, _ = self._acc_state
            s.ctrl[:] = d.ctrl if self._ctrl0 is None else self._ctrl0
            s.qfrc_applied[:] = d.qfrc_applied
            s.xfrc_applied[:] = 0.0 if self._xfrc0 is None else self._xfrc0
        s.qpos[:], s.qvel[:] = qpos, qvel
        mujoco.mj_forward(m, s)
        q, v = mj_to_pin_state(self.imap, qpos, qvel)
        X, _ = velocity_transform(self.imap, q, v)
        return X.T @ (s.qfrc_smooth + s.qfrc_bias)

    # ------------------------------------------------------------------ interaction
    def obstacle_contacts(self) -> ObstaclePeriod:
        """The robot's contacts with each obstacle (:attr:`obstacle_names` order) over the
        last control period, from MuJoCo's contact forces of every MuJoCo step of it
        (:class:`~mptc.sim.mujoco_obstacles.ObstaclePeriod`: the force on each obstacle at
        the period's first step, i.e. at the control tick's state; the mean power into each
        obstacle, the peak total normal force and the make / break transitions over its
        steps). All zero before the first step."""
        if self._obstacle_period is None:
            return ObstaclePeriod.zeros(len(self.obstacle_names))
        return self._obstacle_period

    def _obstacle_contacts_now(self) -> ObstacleSample | None:
        """The robot-obstacle contacts ``data`` holds now (None without obstacles)."""
        if not self.obstacle_names:
            return None
        return obstacle_contacts(self.model, self.data, self._geom_obstacle)

    def _add_obstacle_step(self, s: ObstacleSample, qvel0: np.ndarray, first: bool) -> None:
        """Add one MuJoCo step that started at velocity ``qvel0`` (its contacts ``s``, of its
        start state) to the period. Its power is f . v_c at the step's mean velocity
        (qvel0 + qvel1) / 2: for a force that changes the velocity by M^-1 J^T f h over the
        step (an impact within one step) this is the exact change of kinetic energy it
        causes, 1/2 (v1^T M v1 - v0^T M v0), where the start or the end velocity alone would
        count an impulse that stops the hand twice or not at all."""
        h = self.dt / self.n_substeps
        vel = 0.5 * (qvel0 + self.data.qvel)
        touching = float(s.normal_force.sum()) > CONTACT_FORCE_N
        changed = int(touching != self._obstacle_touching)
        self._obstacle_touching = touching
        power = s.generalized_force @ vel
        if first:
            self._obstacle_period = ObstaclePeriod.start(s, power * h / self.dt, changed)
        else:
            assert self._obstacle_period is not None
            self._obstacle_period.add(s, power * h / self.dt, changed)

    def _substep(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        """One MuJoCo step after the period's first, adding its obstacle contacts."""
        if not self.obstacle_names:
            mujoco.mj_step(m, d)
            return
        qvel0 = d.qvel.copy()
        if self._rk4:  # the contacts of the start state, not of the last RK stage
            mujoco.mj_forward(m, d)
            s = obstacle_contacts(m, d, self._geom_obstacle)
            mujoco.mj_RungeKutta(m, d, 4)
        else:
            mujoco.mj_step(m, d)
            s = obstacle_contacts(m, d, self._geom_obstacle)
        self._add_obstacle_step(s, qvel0, first=False)

    def grab_samples(self) -> dict[str, GrabSample]:
        """The active grabs of the last control tick, by name: the person's force on the
        robot [N], their hand p_h [m], the frame's position [m] and velocity [m/s] (world),
        at the period's first MuJoCo step. A grab not active then is absent."""
        t = self._clock.time - self.dt  # the last step's start
        return {k: g for k, g in self._grab_samples.items() if abs(g.t - t) < 0.5 * self.dt}

    # ------------------------------------------------------------------ contacts
    def contact_wrenches(self, frames: list[str] | None = None) -> dict[str, np.ndarray]:
        """Ground wrench on each contact: {frame: [f (N); torque (Nm)]} in world axes at the
        contact frame's origin, summed over the floor contacts of its geoms (sole box, ball,
        or the link's own geoms; zero when in the air)."""
        info = self.info
        frames = info.sole_frames if frames is None else list(frames)
        for f in frames:
            if f not in self._sole_index:
                raise UnknownFrameError(f, info.sole_frames, what="contact frame with geometry")
        total = self._sole_wrench_array()
        return {f: total[self._sole_index[f]].copy() for f in frames}

    def _sole_wrench_array(self) -> np.ndarray:
        """(n_soles, 6) wrenches in ``info.sole_frames`` order (see :meth:`contact_wrenches`).

        Plain Python floats: with at most a few contacts per foot this is several times
        faster than small-array numpy."""
        n_soles = len(self.info.sole_frames)
        d = self.data
        ncon = d.ncon
        if ncon == 0 or n_soles == 0:
            return np.zeros((n_soles, 6))
        c = d.contact
        geom_sole = self._geom_sole_list
        g1 = c.geom1[:ncon].tolist()
        g2 = c.geom2[:ncon].tolist()
        acc = [[0.0] * 6 for _ in range(n_soles)]
        frames: list = []
        pos: list = []
        sites: list = []
        m, buf = self.model, self._buf6
        for i in range(ncon):
            s = geom_sole[g2[i]]
            sign = 1.0  # the force of geom1 on geom2 is +F in the contact frame
            if s < 0:
                s = geom_sole[g1[i]]
                sign = -1.0
                if s < 0:
                    continue
            if not frames:
                frames = c.frame[:ncon].tolist()
                pos = c.pos[:ncon].tolist()
                sites = d.site_xpos[self._sole_site_ids].tolist()
            mujoco.mj_contactForce(m, d, i, buf)
            f0, f1, f2, t0, t1, t2 = buf.tolist()
            n0, n1, n2, a0, a1, a2, b0, b1, b2 = frames[i]  # rows: normal, tangent 1, tangent 2
            fx = sign * (f0 * n0 + f1 * a0 + f2 * b0)
            fy = sign * (f0 * n1 + f1 * a1 + f2 * b1)
            fz = sign * (f0 * n2 + f1 * a2 + f2 * b2)
            tx = sign * (t0 * n0 + t1 * a0 + t2 * b0)
            ty = sign * (t0 * n1 + t1 * a1 + t2 * b1)
            tz = sign * (t0 * n2 + t1 * a2 + t2 * b2)
            p, o = pos[i], sites[s]
            rx, ry, rz = p[0] - o[0], p[1] - o[1], p[2] - o[2]
            w = acc[s]
            w[0] += fx
            w[1] += fy
            w[2] += fz
            w[3] += tx + ry * fz - rz * fy
            w[4] += ty + rz * fx - rx * fz
            w[5] += tz + rx * fy - ry * fx
        return np.array(acc)

    def touching_floor(self) -> set[str]:
        """Names of the MuJoCo bodies (URDF links) in contact with the floor."""
        d = self.data
        floor = self._floor
        ncon = d.ncon
        if floor is None or ncon == 0:
            return set()
        names = self._geom_body_name
        out: set[str] = set()
        c = d.contact
        for a, b in zip(c.geom1[:ncon].tolist(), c.geom2[:ncon].tolist(), strict=True):
            if a == floor:
                out.add(names[b])
            elif b == floor:
                out.add(names[a])
        return out


__all__ = ["MujocoSimulator", "FREE_JOINT_NAME"]
