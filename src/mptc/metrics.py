"""Scenario metrics, computed from the simulation log (never from expected values).

Keys (a contract read by other tools):

* ``max_untouched_group_deviation_rad`` -- largest |q_group(t) - q_group'(t)| over each
  decoupling check's window, q' from the twin run without the check's event.
* ``max_lyapunov_rate_between_events`` -- the largest actual Vdot (from the simulated
  accelerations) outside the windows of torque offsets and external wrenches.
* ``max_abs_commanded_lyapunov_rate_error`` -- max |Vdot_cmd_err| (eq. 29) over the run.
* ``max_task_force_command_error`` -- max over ticks and tasks of |f_k,des - T_k tau_cmd|
  [N or Nm] (eq. 25): 0 when every task gets its desired force, i.e. the error dynamics (20)
  of the tasks are exactly decoupled (non-conflicting stacks).
* ``final_task_errors`` -- per task, |x_err| at the end [rad or m/rad mixed for 6-D tasks].
* ``controller_tick_median_us`` -- median wall time of one controller tick (logged ticks).
* ``controller_tick_p99_us``, ``controller_tick_max_us`` -- the 99th percentile and the
  largest wall time of a controller tick over every tick of the run (``log["tick_us_all"]``;
  the logged ticks' when a log has no such key, e.g. the RK4 simulator's, which calls the
  controller inside its step).
* ``controller_backend`` -- the tick's backend, "compiled" or "numpy" (:mod:`mptc.backends`).
* ``max_torque_over_limit_Nm`` -- max over ticks and joints of |tau_cmd| - effort limit,
  0 when the solver kept every commanded torque within the model's effort limits.
* ``torque_saturation_fraction`` -- fraction of logged ticks at which some commanded torque
  exceeded its effort limit (by > 1e-6 Nm), i.e. the simulator's actuators saturated (both
  simulators clip to the limits; the torque that acted enters the actual Vdot).
* ``max_joint_limit_violation_rad`` -- max distance of a joint beyond its position limits
  [rad; m for a prismatic joint] (0 inside; joints without limits do not count).
* ``max_velocity_limit_violation_rad_s`` -- max of |v_j| - v_max,j [rad/s or m/s] (0 within).
* ``limited_solves`` -- solves of the fixed-base solver that ran the limited QP (eq. 36
  would have left a torque or joint limit); ``joint_limits_relaxed`` -- solves whose
  joint-limit bounds could not be met within the torque limits and were dropped;
  ``limit_qp_failures`` -- limited QPs that failed altogether (eq. 36's torque clipped).
  Counted per solve (four per control period with the RK4 simulator).
* ``compiled_kernel`` -- whether the tick ran on the compiled backend (``controller_backend``
  is "compiled") or on the numpy one: the tick time depends on it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from mptc.scenarios.spec import RunSpec


def _backend_name(controller: Any) -> str:
    """The name of a controller's backend ("compiled" / "numpy"; "numpy" for an object
    without one, e.g. a user's PD+ callable)."""
    b = getattr(controller, "backend", None)
    return str(getattr(b, "name", "numpy"))


def tick_percentiles(log: dict[str, np.ndarray]) -> dict[str, float | None]:
    """controller_tick_p99_us and controller_tick_max_us (module docstring) [us]."""
    ticks = log.get("tick_us_all")
    if ticks is None or ticks.size == 0:
        ticks = log["tick_us"]
    if ticks.size == 0:
        return {"controller_tick_p99_us": None, "controller_tick_max_us": None}
    return {
        "controller_tick_p99_us": float(np.percentile(ticks, 99)),
        "controller_tick_max_us": float(ticks.max()),
    }


def _outside(t: np.ndarray, windows: list[tuple[float, float]], dt: float) -> np.ndarray:
    mask = np.ones(t.shape, bool)
    for a, b in windows:
        mask &= ~((t >= a - 0.5 * dt) & (t <= b + 0.5 * dt))
    return mask


def limit_metrics(model: Any, log: dict[str, np.ndarray]) -> dict[str, float]:
    """The four limit metrics of the module docstring from the log (joint_pos, v, tau_cmd)."""
    tau = np.abs(log["tau_cmd"])
    lim = model.effort_limit
    limited = np.isfinite(lim) & (lim > 0)
    over = tau[:, limited] - lim[limited]
    n = tau.shape[0]
    out = {
        "max_torque_over_limit_Nm": float(max(over.max(initial=0.0), 0.0)) if n else 0.0,
        "torque_saturation_fraction": float((over > 1e-6).any(axis=1).mean()) if n else 0.0,
    }
    pos = log["joint_pos"] if "joint_pos" in log else model.joint_positions(log["q"])
    lo, hi = model.position_lower, model.position_upper
    ok = np.isfinite(lo) & np.isfinite(hi) & (hi > lo) & (hi - lo < 1e10)
    viol = np.maximum(lo[ok] - pos[:, ok], pos[:, ok] - hi[ok])
    out["max_joint_limit_violation_rad"] = float(max(viol.max(initial=0.0), 0.0)) if n else 0.0
    vmax = model.velocity_limit
    vok = (vmax > 0) & (vmax < 1e10)
    vv = np.abs(log["v"][:, model.n_base :][:, vok]) - vmax[vok]
    out["max_velocity_limit_violation_rad_s"] = float(max(vv.max(initial=0.0), 0.0)) if n else 0.0
    return out


def solver_limit_counts(solver: Any) -> dict[str, int]:
    """limited_solves, joint_limits_relaxed, limit_qp_failures of the module docstring."""
    return {
        "limited_solves": int(getattr(solver, "limited_ticks", 0)),
        "joint_limits_relaxed": int(getattr(solver, "relaxed", 0)),
        "limit_qp_failures": int(getattr(solver, "failed_ticks", 0)),
    }


def compute_metrics(
    built: RunSpec, log: dict[str, np.ndarray], twins: dict[str, dict[str, np.ndarray]]
) -> dict:
    """All metrics of one run; ``twins`` maps an event name to the log of the run without it."""
    run, model = built.settings, built.model
    t = log["t"]
    dt = built.simulator.dt * run.log_every
    windows = built.schedule.windows()
    outside = _outside(t, windows, dt)
    vdot = log["Vdot"]
    # V's step-to-step increase, skipping steps that contain an instantaneous event
    dV = np.diff(log["V"])
    step_ok = outside[1:] & outside[:-1]
    for at in built.schedule.instants():
        step_ok &= ~((t[:-1] < at + 0.5 * dt) & (t[1:] >= at - 0.5 * dt))
    names = [e.task.name for e in built.stack.entries]
    diverged = bool(np.isfinite(log["diverged_at_s"]))
    # a diverged run has no passivity to report: its maxima until the divergence would pass
    outside &= not diverged
    step_ok &= not diverged
    m: dict[str, Any] = {
        "scenario": run.name,
        "controller": built.controller_kind,
        "weighting": built.weighting,
        "robot": run.robot_label,
        "duration_s": float(t[-1]) if t.size else 0.0,
        "diverged": diverged,
        "diverged_at_s": None
        if not np.isfinite(log["diverged_at_s"])
        else float(log["diverged_at_s"]),
        "max_lyapunov_rate_between_events": float(vdot[outside].max()) if outside.any() else None,
        "max_lyapunov_increase_between_events": float(dV[step_ok].max()) if step_ok.any() else None,
        "max_abs_commanded_lyapunov_rate_error": float(np.abs(log["Vdot_cmd_err"]).max()),
        "max_task_force_command_error": float(log["task_force_cmd_err"].max()),
        "max_abs_real_lyapunov_rate_error": float(np.abs(log["Vdot_real"]).max()),
        "lyapunov_initial": float(log["V"][0]),
        "lyapunov_final": float(log["V"][-1]),
        "final_task_errors": {
            n: float(e) for n, e in zip(names, log["task_error"][-1], strict=True)
        },
        "controller_tick_median_us": float(np.median(log["tick_us"])),
        **tick_percentiles(log),
        "controller_backend": _backend_name(built.controller),
        "compiled_kernel": _backend_name(built.controller) == "compiled",
        "max_abs_torque_nm": float(np.abs(log["tau_cmd"]).max()),
        **limit_metrics(model, log),
        **solver_limit_counts(getattr(built.controller, "solver", None)),
        "max_regularization": float(log["regularization"].max()),
        "realtime_factor": float(t[-1] / float(log["wall_time_s"]))
        if float(log["wall_time_s"]) > 0
        else None,
    }
    checks: list[dict[str, Any]] = []
    for chk in built.checks:
        _, vi = model.joint_indices(list(chk.joints))
        ji = vi - model.n_base  # columns of joint_pos (angles, also of continuous joints)
        twin = twins[chk.event]
        n = min(len(twin["t"]), len(t))
        w = (t[:n] >= chk.window[0] - 1e-9) & (t[:n] <= chk.window[1] + 1e-9)
        if not w.any():  # the run ended before the window
            continue
        dev = float(np.abs(log["joint_pos"][:n][w][:, ji] - twin["joint_pos"][:n][w][:, ji]).max())
        # how far the untouched group still was from rest at its setpoint when the event hit:
        # exact decoupling of the positions needs it at rest (its M_k, C_k depend on the rest)
        i = int(np.searchsorted(t, chk.event_at - 1e-9))
        ref = log["joint_ref"][i, ji]
        checks.append(
            {
                "event": chk.event,
                "group": chk.group,
                "window": list(chk.window),
                "max_deviation_rad": dev,
                "group_error_at_event_rad": float(np.linalg.norm(log["joint_pos"][i, ji] - ref)),
                "group_speed_at_event_rad_s": float(np.linalg.norm(log["v"][i, vi])),
            }
        )
    if checks:
        m["decoupling"] = checks
        m["max_untouched_group_deviation_rad"] = max(c["max_deviation_rad"] for c in checks)
    return m
