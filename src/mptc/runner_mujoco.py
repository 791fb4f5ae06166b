"""Closed loop of a floating-base scenario in MuJoCo: QP controller at 1/dt, ZOH torques.

One row per control tick: state (Pinocchio convention), commanded torques and wrenches,
measured contact wrenches and centres of pressure, the Lyapunov analysis with the actual
Vdot from MuJoCo's accelerations, CoM and its reference, QP status.
"""

from __future__ import annotations

import time

import numpy as np
from tqdm import tqdm

from mptc.errors import SolverError, StateError
from mptc.model import centroidal
from mptc.sim.events import ExternalWrench, ReferenceChange, TorqueOffset, VelocityJump, active
from mptc.tasks import CoMTask

Log = dict[str, np.ndarray]


def simulate_mujoco(built, progress: bool = True, label: str = "", on_tick=None) -> Log:  # noqa: ANN001
    """Run a built MuJoCo scenario; returns the log. ``on_tick(t, q, v, metrics)`` is called
    after every tick (videos, viewers)."""
    from mptc.runner import log_tick, new_log

    sc, model, ctrl, sim, sched = (
        built.scenario,
        built.model,
        built.controller,
        built.simulator,
        built.schedule,
    )
    dt = sim.dt
    n = int(round(sc.duration / dt)) + 1
    contacts = ctrl.contacts
    nc = len(contacts)
    nt = len(built.stack.entries)
    na, nb = model.n_act, model.n_base
    log = new_log(
        n,
        model,
        nt,
        {
            "tau_cmd": (na,),
            "com": (3,),
            "com_ref": (3,),
            "wrench_cmd": (nc, 6),
            "wrench_meas": (nc, 6),
            "cop_meas": (nc, 2),
            "contact_pos": (nc, 3),
            "activation": (nc,),
            "qp_ok": (),
            "base_height": (),
            "other_contact": (),
        },
    )
    walk = built.walk
    if walk is not None:
        for name, shape in (
            ("foot_pos", (2, 3)),
            ("foot_ref", (2, 3)),
            ("dcm", (3,)),
            ("dcm_ref", (3,)),
            ("vrp_ref", (3,)),
        ):
            log[name] = np.zeros((n, *shape))
        foot_ids = [model.frame_id(walk.frames[s]) for s in ("left", "right")]
    com_task = next((e.task for e in built.stack.entries if isinstance(e.task, CoMTask)), None)
    by_name = {e.task.name: e.task for e in built.stack.entries}
    frames = [c.frame for c in contacts]
    perturb = [e for e in sched.events if isinstance(e, (TorqueOffset, ExternalWrench))]
    from mptc.sim.mujoco_build import mj_body_name

    sole_bodies = {mj_body_name(sim.model, b) for b in sim.info.sole_bodies.values()}
    sim.reset(built.q0, built.v0)
    bar = tqdm(
        total=n, desc=label or sc.name, unit="tick", delay=1.0, disable=not progress, leave=False
    )
    diverged_at = None
    row = 0
    wall0 = time.perf_counter()
    for i in range(n):
        t = i * dt
        q, v = sim.state()
        for ev in sched.due(t, dt):
            if isinstance(ev, VelocityJump):
                v = v.copy()
                v[ev.v_idx] += ev.delta
                sim.reset(q, v)
            elif isinstance(ev, ReferenceChange):
                by_name[ev.task].set_reference(ev.reference)
        t0 = time.perf_counter()
        try:
            res = ctrl.compute(q, v, t)
        except (SolverError, StateError):
            diverged_at = t
            break
        tick = (time.perf_counter() - t0) * 1e6
        tau_act = res.tau_j.copy()
        sim.clear_wrenches()
        for e in perturb:
            if active(e, t):
                if isinstance(e, TorqueOffset):
                    tau_act += e.tau[nb:]
                else:
                    sim.apply_wrench(e.frame, e.wrench)
        sim.step(tau_act)
        qdd = sim.acceleration()
        log_tick(log, row, t, q, v, qdd, res)
        ct = centroidal(model)
        log["tau_cmd"][row] = res.tau_j
        log["com"][row] = ct.com
        if com_task is not None:
            log["com_ref"][row] = com_task.reference(t)[0]
        meas = sim.contact_wrenches(frames)
        for k, c in enumerate(contacts):
            pl = model.frame(c.frame_id).placement
            Rt, w_world = pl.rotation.T, meas[c.frame]
            w_local = log["wrench_meas"][row, k]  # written in place: contact-frame axes
            w_local[:3] = Rt.dot(w_world[:3])
            w_local[3:] = Rt.dot(w_world[3:])
            fz = w_local[2]
            log["cop_meas"][row, k] = (-w_local[4] / fz, w_local[3] / fz) if fz > 1.0 else np.nan
            log["wrench_cmd"][row, k, : c.dim] = res.wrenches[k]  # the rest stays zero
            log["contact_pos"][row, k] = pl.translation
            log["activation"][row, k] = c.activation(t)
        if walk is not None:
            for j, side in enumerate(("left", "right")):
                log["foot_pos"][row, j] = model.frame(foot_ids[j]).placement.translation
                log["foot_ref"][row, j] = walk.foot_position[side](t)[0]
            log["dcm"][row] = ct.com + walk.plan.b * ct.Jcom.dot(v)
            log["dcm_ref"][row] = walk.plan.dcm(t)[0]
            log["vrp_ref"][row] = walk.plan.vrp(t)
        log["qp_ok"][row] = res.status == "ok"
        log["base_height"][row] = q[2]
        log["other_contact"][row] = bool(sim.touching_floor() - sole_bodies)
        log["tick_us"][row] = tick
        if on_tick is not None:
            info = {
                "CoM err [mm]": 1e3 * float(np.linalg.norm(log["com"][row] - log["com_ref"][row]))
            }
            if walk is not None:
                info = {
                    "DCM err [mm]": 1e3
                    * float(np.linalg.norm(log["dcm"][row] - log["dcm_ref"][row])),
                    "foot err [mm]": 1e3
                    * float(
                        np.linalg.norm(log["foot_pos"][row] - log["foot_ref"][row], axis=1).max()
                    ),
                }
            on_tick(t, q, v, info)
        row += 1
        bar.update(1)
        if q[2] < sc.fall_height:  # fallen: nothing more to learn from this run
            break
    bar.close()
    wall = time.perf_counter() - wall0
    for key in list(log):
        log[key] = log[key][:row]
    log["wall_time_s"] = np.array(wall)
    log["diverged_at_s"] = np.array(np.nan if diverged_at is None else diverged_at)
    return log


def floating_metrics(built, log: Log) -> dict:  # noqa: ANN001
    """Metrics of a floating-base run (see :mod:`mptc.metrics`)."""
    model, sc = built.model, built.scenario
    t = log["t"]
    weight = model.mass * 9.81
    fz = log["wrench_meas"][:, :, 2].sum(axis=1)
    slip = 0.0
    if len(t):
        p0 = log["contact_pos"][0]
        act = log["activation"] >= 1.0
        d = np.linalg.norm((log["contact_pos"] - p0)[:, :, :2], axis=2)
        slip = float(d[act].max()) if act.any() else 0.0
    fell = bool(
        len(t) == 0
        or (log["base_height"] < sc.fall_height).any()
        or log["other_contact"].any()
        or np.isfinite(log["diverged_at_s"])
    )
    com_err = np.linalg.norm(log["com"] - log["com_ref"], axis=1)
    out = {}
    if built.walk is not None and len(t):
        walk = built.walk
        t_end = float(t[-1])
        touches = [e.t for e in walk.schedule.contact_events() if e.kind == "touch"]
        # a step counts once its foot has touched down (and carried load for 0.1 s) unfallen
        done = (
            [tt for tt in touches if tt + 0.1 <= t_end]
            if not fell
            else [tt for tt in touches if tt + 0.1 <= t_end - 0.5]
        )
        ferr = np.linalg.norm(log["foot_pos"] - log["foot_ref"], axis=2)
        act = log["activation"] >= 1.0
        slip = float(
            np.linalg.norm((log["foot_pos"] - log["foot_ref"])[:, :, :2], axis=2)[act].max()
        )
        out = {
            "steps_planned": len(touches),
            "steps_completed": len(done),
            "distance_m": float(np.linalg.norm(log["com"][-1, :2] - log["com"][0, :2])),
            "max_foot_position_error_m": float(ferr.max()),
            "max_dcm_error_m": float(np.linalg.norm(log["dcm"] - log["dcm_ref"], axis=1).max()),
        }
        com_err = np.linalg.norm(log["com"] - np.array([walk.plan.com(x)[0] for x in t]), axis=1)
    return out | {
        "fell": fell,
        "fall_height_m": sc.fall_height,
        "max_com_error_m": float(com_err.max()) if len(t) else None,
        "max_foot_slip_m": slip,
        "contact_force_sum_over_weight": float(fz.mean() / weight) if len(t) else None,
        "qp_failures": int((log["qp_ok"] == 0).sum()),
        "max_abs_torque_nm": float(np.abs(log["tau_cmd"]).max()) if len(t) else None,
        "simulated_s": float(t[-1]) if len(t) else 0.0,
    }
