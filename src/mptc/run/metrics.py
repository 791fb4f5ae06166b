"""Metrics of one run from its log: :func:`mptc.metrics.compute_metrics` for every run, plus
:func:`floating_metrics` when the log has contacts (the keys of ``metrics.json`` are a
contract, see :mod:`mptc.metrics` and :func:`floating_metrics`)."""

from __future__ import annotations

import numpy as np

from mptc.metrics import compute_metrics
from mptc.run.interaction import interaction_metrics
from mptc.run.recorders import Log
from mptc.scenarios.spec import RunSpec


def run_metrics(built: RunSpec, log: Log, twins: dict[str, Log]) -> dict:
    """All metrics of one run; ``twins``: event name -> log of the run without that event."""
    m = compute_metrics(built, log, twins)
    if "wrench_meas" in log:  # a run of a contact simulator (ContactRecorder)
        m.update(floating_metrics(built, log))
    if "obstacle_normal_force" in log or "grab_force" in log:
        m.update(interaction_metrics(built, log))
    return m


def floating_metrics(built: RunSpec, log: Log) -> dict:
    """Metrics of a run with contacts: ``fell`` (base below ``fall_height``, a body other than
    the soles on the floor, diverged, or ``falling_at_end``: see :func:`falling_at_end`), ``max_com_error_m``, ``max_foot_slip_m`` (of active
    contacts, xy), ``contact_force_sum_over_weight``, ``qp_failures``, ``max_abs_torque_nm``,
    ``simulated_s``; walking runs add ``steps_planned``, ``steps_completed`` (touch-down + 0.1
    s, unfallen), ``distance_m``, ``max_foot_position_error_m``, ``max_dcm_error_m``."""
    model = built.model
    t = log["t"]
    weight = model.mass * 9.81
    fz = log["wrench_meas"][:, :, 2].sum(axis=1)
    slip = 0.0
    if len(t):
        p0 = log["contact_pos"][0]
        act = log["activation"] >= 1.0
        d = np.linalg.norm((log["contact_pos"] - p0)[:, :, :2], axis=2)
        slip = float(d[act].max()) if act.any() else 0.0
    falling = falling_at_end(t, log["base_height"])
    fell = bool(
        len(t) == 0
        or (log["base_height"] < built.fall_height).any()
        or log["other_contact"].any()
        or np.isfinite(log["diverged_at_s"])
        or falling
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
        "falling_at_end": falling,
        "fall_height_m": built.fall_height,
        # None without a CoM reference (no CoM task, not a walk): there is no error to report
        "max_com_error_m": float(com_err[np.isfinite(com_err)].max())
        if np.isfinite(com_err).any()
        else None,
        "max_foot_slip_m": slip,
        "contact_force_sum_over_weight": float(fz.mean() / weight) if len(t) else None,
        "qp_failures": int((log["qp_ok"] == 0).sum()),
        "contact_mismatch_s": contact_mismatch_s(
            t,
            log["activation"],
            log["contact_pos"] - _floor_heights(built),
            log["wrench_cmd"],
            log["wrench_meas"],
        ),
        "qp_recoveries": int(log["qp_recovered"].sum()) if "qp_recovered" in log else 0,
        "max_consecutive_qp_failures": _longest_run(log["qp_ok"] == 0),
        "max_abs_torque_nm": float(np.abs(log["tau_cmd"]).max()) if len(t) else None,
        "simulated_s": float(t[-1]) if len(t) else 0.0,
    }


def first_failure_s(
    t: np.ndarray,
    base_height: np.ndarray,
    other_contact: np.ndarray,
    diverged_at_s: float,
    fall_height: float,
) -> float | None:
    """The time [s] of the first failure of any kind, None without one: the first tick with
    the base below ``fall_height`` or a body other than the soles on the floor, the
    divergence, or, for a base still falling at the end (:func:`falling_at_end`), the first
    tick from which it stays more than :data:`FALLING_DROP_M` below its start. (The run goes
    on after a thigh touches the floor: the end of the run is not when it failed.)"""
    h = np.asarray(base_height, dtype=float)
    times = [float(diverged_at_s)] if np.isfinite(diverged_at_s) else []
    if len(t) == 0:
        return times[0] if times else None
    bad = (h < fall_height) | np.asarray(other_contact, dtype=bool)
    if bad.any():
        times.append(float(t[int(np.argmax(bad))]))
    if falling_at_end(t, h):
        high = np.flatnonzero(~(h < h[0] - FALLING_DROP_M))  # ticks not yet that low
        times.append(float(t[high[-1] + 1 if len(high) else 0]))
    return min(times) if times else None


def _floor_heights(built: RunSpec) -> np.ndarray:
    """(n_contacts, 3) with each contact point's height above the floor when touching in z
    (a ball foot's radius), so that contact positions less it are on z = 0."""
    cs = list(getattr(built.controller, "contacts", []))
    out = np.zeros((len(cs), 3))
    out[:, 2] = [c.floor_height for c in cs]
    return out


#: an active contact whose frame is this far [m] from the floor (z = 0) is not in contact
MISMATCH_GAP_M = 0.02
#: ... nor one that is commanded this much normal force [N] while the floor gives under 1 N
MISMATCH_FORCE_N = 50.0


def contact_mismatch_s(
    t: np.ndarray,
    activation: np.ndarray,
    contact_pos: np.ndarray,
    wrench_cmd: np.ndarray,
    wrench_meas: np.ndarray,
) -> float:
    """Time [s] during which some contact is active (s > 0) in the controller but not in the
    simulation: its frame more than :data:`MISMATCH_GAP_M` from the floor, or more than
    :data:`MISMATCH_FORCE_N` of normal force commanded while the floor gives less than 1 N
    (e.g. a contact declared active with its foot in the air, whose commanded force then
    acts on nothing)."""
    if len(t) < 2 or activation.size == 0:
        return 0.0
    active = activation > 0.0
    away = np.abs(contact_pos[:, :, 2]) > MISMATCH_GAP_M
    unloaded = (wrench_cmd[:, :, 2] > MISMATCH_FORCE_N) & (wrench_meas[:, :, 2] < 1.0)
    bad = (active & (away | unloaded)).any(axis=1)
    return float(bad.sum() * np.median(np.diff(t)))


#: a base still this far [m] below its start and sinking this fast [m/s] at the end falls
FALLING_DROP_M, FALLING_RATE_M_S = 0.05, 0.1


def falling_at_end(t: np.ndarray, base_height: np.ndarray, window_s: float = 0.2) -> bool:
    """Whether the base is still going down at the end of the run: more than
    :data:`FALLING_DROP_M` below its initial height and sinking faster than
    :data:`FALLING_RATE_M_S` over the last ``window_s``. Such a run has not survived, even if
    the base has not reached ``fall_height`` yet (a push run 3 s long counted a robot that
    was falling slowly as survived)."""
    h = np.asarray(base_height, dtype=float)
    if len(t) < 2 or not np.isfinite(h).all():
        return False
    k = int(np.searchsorted(t, t[-1] - window_s))
    dt = float(t[-1] - t[k])
    if dt <= 0.0:
        return False
    rate = (h[-1] - h[k]) / dt
    return bool(h[-1] < h[0] - FALLING_DROP_M and rate < -FALLING_RATE_M_S)


def _longest_run(flags: np.ndarray) -> int:
    """The longest run of consecutive True entries."""
    best = run = 0
    for f in flags.tolist():
        run = run + 1 if f else 0
        best = max(best, run)
    return best


__all__ = ["first_failure_s", "floating_metrics", "run_metrics"]
