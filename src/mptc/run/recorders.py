"""What one closed-loop run logs per logged tick: one recorder per kind of run.

Every recorder declares its log keys with the shape of one row (:attr:`Recorder.shapes`;
the loop preallocates all rows once) and writes row ``row`` in place from the tick's state,
the simulated accelerations and the controller result. The keys of ``log.npz`` are a
contract read by other tools (plots, ``mptc compare``, metrics):

* :class:`StateRecorder` (every run): t, q, v, qdd, joint_pos (the actuated joints'
  coordinates [rad or m]: a continuous joint's angle, not its (cos, sin) entries of q), tau_cmd, the Lyapunov analysis
  (V, V_k, Vdot_des, Vdot_cmd_err, Vdot_cmd, Vdot, Vdot_real; eqs. 26-33), task_error,
  task_error_rows / task_velocity_error_rows (every row of x_err / xd_err in its own unit),
  task_force_cmd_err (eq. 25), tick_us, regularization.
* :class:`CartesianRecorder` (stacks with Cartesian tasks): cartesian_target, cartesian_pose.
* :class:`JointRecorder` (simulators without contacts): tau_applied, joint_ref.
* :class:`ContactRecorder` (contact simulators): com, com_ref, commanded / measured
  wrenches, CoPs, contact positions, activations, qp_ok, qp_recovered, base_height,
  other_contact.
* :class:`WalkRecorder` (scenarios with a walking plan): feet, DCM and VRP with references.

Recorders read only the public fields of a controller result: ``tau``, ``tau_j``,
``wrenches``, ``status``, ``lyapunov``, ``regularization``, ``stacked_terms``.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
import pinocchio as pin

from mptc import lyapunov
from mptc.model import RobotModel, centroidal
from mptc.scenarios.spec import RunSpec
from mptc.sim.base import ContactSimulator
from mptc.tasks import CartesianTask, CoMTask, JointTask

Log = dict[str, np.ndarray]


def joint_torques(res: Any, model: RobotModel) -> np.ndarray:
    """The actuated joint torques (n_act) of a controller result: ``res.tau_j``, or the joint
    rows of ``res.tau`` for results that do not carry it."""
    tau_j = getattr(res, "tau_j", None)
    return res.tau[model.n_base :] if tau_j is None else tau_j


class Recorder(Protocol):
    """One group of log keys, written row by row."""

    shapes: dict[str, tuple[int, ...]]
    """log key -> shape of one row."""

    def record(
        self, log: Log, row: int, t: float, q: np.ndarray, v: np.ndarray, qdd: np.ndarray, res: Any
    ) -> None:
        """Write row ``row``: tick at time ``t`` [s] from (q, v), qdd of the step, result."""

    def overlay(self, log: Log, row: int) -> dict[str, float] | None:
        """A few numbers of row ``row`` to show in a video frame (None: nothing to show)."""


def new_log(n_rows: int, recorders: list[Recorder]) -> Log:
    """Zeroed arrays of ``n_rows`` rows for the keys of all ``recorders``."""
    return {k: np.zeros((n_rows, *s)) for r in recorders for k, s in r.shapes.items()}


class StateRecorder:
    """State, commanded joint torques and the Lyapunov analysis of every tick (eqs. 25-33);
    the actual Vdot comes from the simulated accelerations ``qdd``."""

    def __init__(self, model: RobotModel, n_tasks: int, n_rows: int) -> None:
        self.model = model
        self.shapes: dict[str, tuple[int, ...]] = {
            "q": (model.nq,),
            "v": (model.nv,),
            "qdd": (model.nv,),
            "V_k": (n_tasks,),
            "task_error": (n_tasks,),
            "task_error_rows": (n_rows,),
            "task_velocity_error_rows": (n_rows,),
            "tau_cmd": (model.n_act,),
            "joint_pos": (model.n_act,),
        }
        for k in (
            "t",
            "task_force_cmd_err",
            "V",
            "Vdot_des",
            "Vdot_cmd_err",
            "Vdot_cmd",
            "Vdot",
            "Vdot_real",
            "tick_us",
            "regularization",
        ):
            self.shapes[k] = ()

    def record(
        self, log: Log, row: int, t: float, q: np.ndarray, v: np.ndarray, qdd: np.ndarray, res: Any
    ) -> None:
        ly, tau, st = res.lyapunov, res.tau, res.stacked_terms
        log["t"][row] = t
        log["q"][row], log["v"][row], log["qdd"][row] = q, v, qdd
        log["joint_pos"][row] = self.model.joint_positions(q)
        vdot = lyapunov.actual_rate_stacked(st, qdd, v)
        # |x_err| per task (S sums each task's rows); max |f_k,des - T_k tau| (eq. 25)
        log["task_error"][row] = np.sqrt((st.x_err * st.x_err).dot(st.layout.S))
        # every row in its own unit (task_row_units): x_err and xd_err of eq. (7)
        log["task_error_rows"][row], log["task_velocity_error_rows"][row] = st.x_err, st.xd_err
        log["task_force_cmd_err"][row] = np.abs(st.f_passive - st.ts.T.dot(tau)).max()
        log["V_k"][row], log["V"][row] = ly.V_k, ly.V
        log["Vdot_des"][row], log["Vdot_cmd_err"][row] = ly.Vdot_des, ly.Vdot_cmd_err
        log["Vdot_cmd"][row], log["Vdot"][row] = ly.Vdot_cmd, vdot
        log["Vdot_real"][row] = vdot - ly.Vdot_cmd
        log["tau_cmd"][row] = joint_torques(res, self.model)
        log["regularization"][row] = res.regularization

    def overlay(self, log: Log, row: int) -> dict[str, float] | None:
        return {"V": float(log["V"][row])}


def task_leaves(task: object) -> list:
    """The task itself, the tasks a merged (FC-PTC) task is made of, or the task a row
    (FD-PTC) belongs to."""
    parent = getattr(task, "parent", None)
    if parent is not None:
        return task_leaves(parent)
    sub = getattr(task, "tasks", None)
    return [task] if sub is None else [leaf for t in sub for leaf in task_leaves(t)]


def row_metadata(stack: Any) -> Log:
    """Per stack row: its label, the unit of its x_err and the user task it belongs to (a
    merged (FC-PTC) or single-row (FD-PTC) task resolves to its own tasks)."""
    labels: list[str] = []
    units: list[str] = []
    owners: list[Any] = []
    for e in stack.entries:
        leaves = task_leaves(e.task)
        labels += e.task.row_labels()
        units += e.task.row_units()
        owners += (
            leaves * e.task.dim
            if len(leaves) == 1
            else [leaf for leaf in leaves for _ in range(leaf.dim)]
        )
    return {
        "task_row_labels": np.array(labels, dtype=str),
        "task_row_units": np.array(units, dtype=str),
        "task_row_owner": np.array([o.name for o in owners], dtype=str),
    }


def stack_leaves(stack: Any) -> list:
    """The distinct user tasks of a stack (:func:`task_leaves` of every entry, once each)."""
    out: list = []
    for e in stack.entries:
        out += [leaf for leaf in task_leaves(e.task) if all(leaf is not o for o in out)]
    return out


class CartesianRecorder:
    """Target and actual pose of every Cartesian task (foot tasks of a walk included): position
    [m] and orientation as a unit quaternion (x, y, z, w), world frame."""

    def __init__(self, model: RobotModel, stack: Any) -> None:
        self.model = model
        self.tasks = [t for t in stack_leaves(stack) if isinstance(t, CartesianTask)]
        n = len(self.tasks)
        # the pose of the logged q: the model may hold a later state (RK4 stages)
        self._data = model.model.createData()
        self.shapes: dict[str, tuple[int, ...]] = {
            "cartesian_target": (n, 7),
            "cartesian_pose": (n, 7),
        }

    def record(
        self, log: Log, row: int, t: float, q: np.ndarray, v: np.ndarray, qdd: np.ndarray, res: Any
    ) -> None:
        pin.framesForwardKinematics(self.model.model, self._data, q)
        for k, task in enumerate(self.tasks):
            target, pose = log["cartesian_target"][row, k], log["cartesian_pose"][row, k]
            target[:3] = task.position(t)[0]
            target[3:] = pin.Quaternion(task.orientation(t)[0]).coeffs()
            pl = self._data.oMf[task.frame_id]
            pose[:3] = pl.translation
            pose[3:] = pin.Quaternion(pl.rotation).coeffs()

    def overlay(self, log: Log, row: int) -> dict[str, float] | None:
        return None


class JointRecorder:
    """The generalized torque that acted (``sim.applied_torque()``: command, perturbations,
    friction) and the joint tasks' references (NaN for joints without one), for the
    decoupling checks of fixed-base runs."""

    def __init__(self, model: RobotModel, stack: Any, sim: Any) -> None:
        self.model, self.sim = model, sim
        self.joint_tasks = [t for t in stack_leaves(stack) if isinstance(t, JointTask)]
        self.shapes: dict[str, tuple[int, ...]] = {
            "tau_applied": (model.nv,),
            "joint_ref": (model.n_act,),
        }

    def record(
        self, log: Log, row: int, t: float, q: np.ndarray, v: np.ndarray, qdd: np.ndarray, res: Any
    ) -> None:
        log["tau_applied"][row] = self.sim.applied_torque()
        jr = log["joint_ref"][row]
        jr[:] = np.nan
        nb = self.model.n_base
        for jt in self.joint_tasks:
            jr[jt.v_idx - nb] = jt.reference(t)[0]

    def overlay(self, log: Log, row: int) -> dict[str, float] | None:
        return None


class ContactRecorder:
    """Centre of mass and its reference, commanded (``res.wrenches``, contact frame) and
    measured ground wrenches (rotated into the contact frame's axes), centres of pressure,
    contact positions and activations, QP status, base height (NaN for a fixed base) and whether
    a body other than the soles touches the floor (a fall)."""

    def __init__(self, model: RobotModel, stack: Any, contacts: list, sim: ContactSimulator):
        self.model, self.contacts, self.sim = model, contacts, sim
        self.frames = [c.frame for c in contacts]
        # FC-PTC / FD-PTC stacks hold the CoM task merged or split: look among their tasks
        self.com_task = next((t for t in stack_leaves(stack) if isinstance(t, CoMTask)), None)
        self.sole_bodies = sim.sole_body_names
        self.floating = model.floating_base
        nc = len(contacts)
        self.shapes: dict[str, tuple[int, ...]] = {
            "com": (3,),
            "com_ref": (3,),
            "wrench_cmd": (nc, 6),
            "wrench_meas": (nc, 6),
            "cop_meas": (nc, 2),
            "contact_pos": (nc, 3),
            "activation": (nc,),
            "qp_ok": (),
            "qp_recovered": (),
            "base_height": (),
            "other_contact": (),
        }

    def record(
        self, log: Log, row: int, t: float, q: np.ndarray, v: np.ndarray, qdd: np.ndarray, res: Any
    ) -> None:
        model = self.model
        log["com"][row] = centroidal(model).com
        if self.com_task is not None:
            log["com_ref"][row] = self.com_task.reference(t)[0]
        else:  # no CoM reference: no CoM error either
            log["com_ref"][row] = np.nan
        if self.contacts:
            meas = self.sim.contact_wrenches(self.frames)
            for k, c in enumerate(self.contacts):
                pl = model.frame(c.frame_id).placement
                # into the contact's axes (world-axes contacts: as measured)
                Rt, w_world = (np.eye(3) if c.world_axes else pl.rotation.T), meas[c.frame]
                w_local = log["wrench_meas"][row, k]  # written in place: contact-frame axes
                w_local[:3] = Rt.dot(w_world[:3])
                w_local[3:] = Rt.dot(w_world[3:])
                fz = w_local[2]
                log["cop_meas"][row, k] = (
                    (-w_local[4] / fz, w_local[3] / fz) if fz > 1.0 else np.nan
                )
                log["wrench_cmd"][row, k, : c.dim] = res.wrenches[k]  # the rest stays zero
                log["contact_pos"][row, k] = pl.translation
                log["activation"][row, k] = c.activation(t)
        # qp_ok: a QP solution was commanded (first try or recovered, see mptc.solvers.qp)
        status = getattr(res, "status", "ok")
        log["qp_ok"][row] = not status.startswith("failed")
        log["qp_recovered"][row] = status.startswith("recovered")
        log["base_height"][row] = q[2] if self.floating else np.nan  # [m]
        log["other_contact"][row] = bool(self.sim.touching_floor() - self.sole_bodies)

    def overlay(self, log: Log, row: int) -> dict[str, float] | None:
        return {"CoM err [mm]": 1e3 * float(np.linalg.norm(log["com"][row] - log["com_ref"][row]))}


class WalkRecorder:
    """Foot positions, DCM xi = c + b cdot and the plan's references (DCM, VRP)."""

    def __init__(self, model: RobotModel, walk: Any) -> None:
        self.model, self.walk = model, walk
        self.foot_ids = [model.frame_id(walk.frames[s]) for s in ("left", "right")]
        self.shapes: dict[str, tuple[int, ...]] = {
            "foot_pos": (2, 3),
            "foot_ref": (2, 3),
            "dcm": (3,),
            "dcm_ref": (3,),
            "vrp_ref": (3,),
        }

    def record(
        self, log: Log, row: int, t: float, q: np.ndarray, v: np.ndarray, qdd: np.ndarray, res: Any
    ) -> None:
        model, walk = self.model, self.walk
        for j, side in enumerate(("left", "right")):
            log["foot_pos"][row, j] = model.frame(self.foot_ids[j]).placement.translation
            log["foot_ref"][row, j] = walk.foot_position[side](t)[0]
        ct = centroidal(model)
        log["dcm"][row] = ct.com + walk.plan.b * ct.Jcom.dot(v)
        log["dcm_ref"][row] = walk.plan.dcm(t)[0]
        log["vrp_ref"][row] = walk.plan.vrp(t)

    def overlay(self, log: Log, row: int) -> dict[str, float] | None:
        foot = np.linalg.norm(log["foot_pos"][row] - log["foot_ref"][row], axis=1).max()
        return {
            "DCM err [mm]": 1e3 * float(np.linalg.norm(log["dcm"][row] - log["dcm_ref"][row])),
            "foot err [mm]": 1e3 * float(foot),
        }


def overlay(recorders: list[Recorder], log: Log, row: int) -> dict[str, float]:
    """What to show of row ``row`` in a video frame: the overlay of the last recorder that has
    one (walking before contacts before the state's V)."""
    for r in reversed(recorders):
        shown = r.overlay(log, row)
        if shown is not None:
            return shown
    return {}


def recorders_for(built: RunSpec) -> list[Recorder]:
    """The recorders of a built run: state always; contacts (and walking) for a contact
    simulator, joint torques and references otherwise (the log keys of each kind of run are
    a contract)."""
    model, sim = built.model, built.simulator
    stack = built.stack
    recs: list[Recorder] = [StateRecorder(model, len(stack.entries), stack.dim)]
    if any(isinstance(t, CartesianTask) for t in stack_leaves(stack)):
        recs.append(CartesianRecorder(model, stack))
    if isinstance(sim, ContactSimulator):
        contacts = list(getattr(built.controller, "contacts", []))
        recs.append(ContactRecorder(model, built.stack, contacts, sim))
        if built.walk is not None:
            recs.append(WalkRecorder(model, built.walk))
    else:
        recs.append(JointRecorder(model, built.stack, sim))
    from mptc.run.interaction import interaction_recorder  # it imports this module

    inter = interaction_recorder(built)
    if inter is not None:
        recs.append(inter)
    return recs


__all__ = [
    "Log",
    "Recorder",
    "StateRecorder",
    "JointRecorder",
    "CartesianRecorder",
    "ContactRecorder",
    "WalkRecorder",
    "recorders_for",
    "new_log",
    "overlay",
    "joint_torques",
    "task_leaves",
    "stack_leaves",
    "row_metadata",
]
