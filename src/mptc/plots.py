"""PNG plots in the style of the paper's figures (matplotlib, no display needed)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from mptc.extras import needs

with needs("cli"):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

from mptc.walking.footsteps import rot_z  # noqa: E402

#: most curves in one panel of torques.png (more joints: panels per kinematic chain)
MAX_LINES_PER_PANEL = 8
#: share of the first rows left out of torques.png's axis range (the first ticks' transient)
SKIP_FIRST = 0.02


def _mark(ax: plt.Axes, windows: list[tuple[float, float]], instants: list[float]) -> None:
    for a, b in windows:
        ax.axvspan(a, b, color="0.9", zorder=0)
    for t in instants:
        ax.axvline(t, color="0.6", lw=0.8, ls=":", zorder=0)


def plot_run(
    log: dict,
    names: dict,
    out: Path,
    title: str = "",
    windows: list[tuple[float, float]] | None = None,
    instants: list[float] | None = None,
) -> list[Path]:
    """joints.png (angles vs references), lyapunov.png (V, psi_k V_k; rates), torques.png."""
    windows, instants = windows or [], instants or []
    t = log["t"]
    joints = [str(j) for j in names["joint_names"]]
    tasks = [str(n) for n in names["task_names"]]
    psi = np.asarray(names["psi"], float)
    # joint angles: log key joint_pos (a continuous joint's angle); logs written before it
    # existed have only q, whose last n_act entries are the angles of a revolute robot
    pos = log["joint_pos"] if "joint_pos" in log else log["q"][:, -log["joint_ref"].shape[1] :]
    files = []

    fig, ax = plt.subplots(figsize=(7, 4.2))
    for j, name in enumerate(joints):
        (line,) = ax.plot(t, pos[:, j], lw=1.2, label=name)
        if np.isfinite(log["joint_ref"][:, j]).any():
            ax.plot(t, log["joint_ref"][:, j], ls="--", lw=1.0, color=line.get_color())
    _mark(ax, windows, instants)
    ax.set(
        xlabel="t [s]",
        ylabel="joint angle [rad]",
        title=f"{title}\njoint angles (dashed: references)",
    )
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    files.append(_save(fig, out / "joints.png"))

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    a1.semilogy(t, np.maximum(log["V"], 1e-12), color="k", lw=1.6, label="V")
    for k, name in enumerate(tasks):
        a1.semilogy(t, np.maximum(psi[k] * log["V_k"][:, k], 1e-12), lw=1.0, label=f"psi V_{name}")
    _mark(a1, windows, instants)
    a1.set(ylabel="Lyapunov value [J]", title=f"{title}\nV = sum psi_k V_k (eq. 26)")
    a1.legend(fontsize=7)
    a1.grid(alpha=0.3, which="both")
    a2.plot(t, log["Vdot"], color="k", lw=1.4, label="Vdot (simulated)")
    a2.plot(t, log["Vdot_des"], lw=1.0, label="Vdot_des")
    a2.plot(t, log["Vdot_cmd_err"], lw=1.0, label="Vdot_cmd_err (eq. 29)")
    a2.plot(t, log["Vdot_real"], lw=1.0, label="Vdot_real (eq. 33)")
    a2.set_yscale("symlog", linthresh=1e-3)
    _mark(a2, windows, instants)
    a2.set(xlabel="t [s]", ylabel="rate [W]")
    a2.legend(fontsize=7)
    a2.grid(alpha=0.3)
    files.append(_save(fig, out / "lyapunov.png"))

    limits = names.get("effort_limit")
    fig = torque_figure(t, log["tau_cmd"], joints, limits, title, windows, instants)
    files.append(_save(fig, out / "torques.png"))
    return files


def plot_floating(
    log: dict,
    names: dict,
    out: Path,
    contacts: list[str],
    title: str = "",
    windows: list[tuple[float, float]] | None = None,
) -> list[Path]:
    """com.png (CoM and reference), contacts.png (normal forces, CoP per contact),
    torques.png, lyapunov.png (V and psi_k V_k of the tasks)."""
    windows = windows or []
    t = log["t"]
    files = []
    fig, axes = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
    for i, (ax, lab) in enumerate(zip(axes, "xyz", strict=True)):
        ax.plot(t, log["com"][:, i], lw=1.3, label="CoM")
        ax.plot(t, log["com_ref"][:, i], ls="--", lw=1.0, label="reference")
        ax.set_ylabel(f"{lab} [m]")
        _mark(ax, windows, [])
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[0].set_title(f"{title}\ncentre of mass")
    axes[-1].set_xlabel("t [s]")
    files.append(_save(fig, out / "com.png"))

    fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    for k, name in enumerate(contacts):
        (line,) = a1.plot(t, log["wrench_meas"][:, k, 2], lw=1.2, label=f"{name} measured")
        a1.plot(
            t,
            log["wrench_cmd"][:, k, 2],
            ls="--",
            lw=1.0,
            color=line.get_color(),
            label=f"{name} commanded",
        )
        a2.plot(t, log["cop_meas"][:, k, 0], lw=1.0, label=name)
        a3.plot(t, log["cop_meas"][:, k, 1], lw=1.0, label=name)
    a1.set(ylabel="normal force [N]", title=f"{title}\ncontact forces and centres of pressure")
    a2.set(ylabel="CoP x [m]")
    a3.set(ylabel="CoP y [m]", xlabel="t [s]")
    for a in (a1, a2, a3):
        _mark(a, windows, [])
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    files.append(_save(fig, out / "contacts.png"))

    joints = [str(j) for j in names["joint_names"]]
    fig = torque_figure(t, log["tau_cmd"], joints, names.get("effort_limit"), title, windows)
    files.append(_save(fig, out / "torques.png"))

    fig, ax = plt.subplots(figsize=(7, 3.8))
    psi = np.asarray(names["psi"], float)
    for k, name in enumerate(names["task_names"]):
        ax.semilogy(t, np.maximum(psi[k] * log["V_k"][:, k], 1e-12), lw=1.0, label=f"psi V_{name}")
    ax.semilogy(t, np.maximum(log["V"], 1e-12), color="k", lw=1.5, label="V")
    _mark(ax, windows, [])
    ax.set(xlabel="t [s]", ylabel="[J]", title=f"{title}\nLyapunov values of the tasks")
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3, which="both")
    files.append(_save(fig, out / "lyapunov.png"))
    return files


def plot_walking(
    log: dict,
    out: Path,
    footsteps: list,
    sole: tuple[float, float] = (0.21, 0.13),
    title: str = "",
    windows: list[tuple[float, float]] | None = None,
) -> list[Path]:
    """walk_top.png (footprints, DCM, CoM and VRP, reference and actual) and foot_errors.png."""
    from matplotlib.patches import Polygon  # the cli extra, imported above

    windows = windows or []
    files = []
    fig, ax = plt.subplots(figsize=(8, 5))
    L, W = sole
    corners = np.array([[L / 2, W / 2], [-L / 2, W / 2], [-L / 2, -W / 2], [L / 2, -W / 2]])
    for fs in footsteps:
        pts = corners @ rot_z(fs.yaw)[:2, :2].T + fs.position[:2]
        ax.add_patch(
            Polygon(
                pts,
                closed=True,
                fill=False,
                ec="tab:blue" if fs.side == "left" else "tab:red",
                lw=0.8,
            )
        )
    ax.plot(log["vrp_ref"][:, 0], log["vrp_ref"][:, 1], color="0.6", lw=0.8, label="VRP reference")
    ax.plot(
        log["dcm_ref"][:, 0],
        log["dcm_ref"][:, 1],
        "--",
        color="tab:green",
        lw=1.0,
        label="DCM reference",
    )
    ax.plot(log["dcm"][:, 0], log["dcm"][:, 1], color="tab:green", lw=1.2, label="DCM")
    ax.plot(log["com"][:, 0], log["com"][:, 1], color="k", lw=1.2, label="CoM")
    ax.set(
        xlabel="x [m]",
        ylabel="y [m]",
        title=f"{title}\nfootprints (blue left, red right), DCM, CoM, VRP",
    )
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    files.append(_save(fig, out / "walk_top.png"))

    fig, ax = plt.subplots(figsize=(7, 3.6))
    t = log["t"]
    for j, side in enumerate(("left", "right")):
        ax.plot(
            t,
            1e3 * np.linalg.norm(log["foot_pos"][:, j] - log["foot_ref"][:, j], axis=1),
            lw=1.0,
            label=f"{side} foot",
        )
    ax.plot(t, 1e3 * np.linalg.norm(log["dcm"] - log["dcm_ref"], axis=1), lw=1.0, label="DCM")
    _mark(ax, windows, [])
    ax.set(
        xlabel="t [s]",
        ylabel="error [mm]",
        title=f"{title}\nfoot position and DCM errors (grey: push window)",
    )
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    files.append(_save(fig, out / "foot_errors.png"))
    return files


def plot_comparison(runs: list[tuple[str, dict, dict]], out: Path, title: str = "") -> Path:
    """Side-by-side V(t) and joint errors of several runs: (label, log, names) each."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for label, log, _names in runs:
        axes[0].semilogy(log["t"], np.maximum(log["V"], 1e-12), lw=1.3, label=label)
        axes[1].semilogy(
            log["t"], np.maximum(np.abs(log["Vdot_cmd_err"]), 1e-16), lw=1.0, label=label
        )
    axes[0].set(xlabel="t [s]", ylabel="V [J]", title="overall Lyapunov value V")
    axes[1].set(
        xlabel="t [s]", ylabel="|Vdot_cmd_err| [W]", title="commanded Lyapunov rate error (eq. 29)"
    )
    for a in axes:
        a.grid(alpha=0.3, which="both")
        a.legend(fontsize=8)
    fig.suptitle(title)
    return _save(fig, out / "comparison.png")


def joint_groups(joints: list[str], max_lines: int = MAX_LINES_PER_PANEL) -> list[list[int]]:
    """Panels of torques.png: joint indices grouped by kinematic chain, read from the names'
    prefix (``leg_left_3_joint`` -> ``leg_left``: the name without digits and the word
    "joint"); chains of fewer than 3 joints share one panel; a panel holds at most
    ``max_lines`` joints (a longer chain is split). All joints in one panel when they fit."""
    if len(joints) <= max_lines:
        return [list(range(len(joints)))]
    chains: dict[str, list[int]] = {}
    for j, name in enumerate(joints):
        words = [w for w in re.split(r"[^A-Za-z]+", name.lower()) if w and w != "joint"]
        chains.setdefault("_".join(words) or name, []).append(j)
    small = [j for js in chains.values() if len(js) < 3 for j in js]
    groups = [js for js in chains.values() if len(js) >= 3] + ([sorted(small)] if small else [])
    return [g[i : i + max_lines] for g in groups for i in range(0, len(g), max_lines)]


def robust_range(values: np.ndarray, skip: float = SKIP_FIRST) -> tuple[float, float]:
    """The y range of a torque panel: the 1st-99th percentile of ``values`` (rows: ticks)
    without the first ``skip`` share of rows (at least the first one), 10 % margin: the first
    tick's transient does not set the scale."""
    n = len(values)
    start = min(max(1, int(np.ceil(skip * n))), n - 1) if n > 1 else 0
    rest = values[start:]
    rest = rest[np.isfinite(rest)]
    if rest.size == 0:
        return -1.0, 1.0
    lo, hi = np.percentile(rest, [1, 99])
    pad = 0.1 * max(hi - lo, 1e-3 * max(abs(lo), abs(hi)), 1e-6)
    return float(lo - pad), float(hi + pad)


def torque_figure(
    t: np.ndarray,
    tau: np.ndarray,
    joints: list[str],
    limits: np.ndarray | None = None,
    title: str = "",
    windows: list[tuple[float, float]] | None = None,
    instants: list[float] | None = None,
) -> plt.Figure:
    """Commanded joint torques [Nm] against their effort limits (dashed, same colour), one
    panel per group of :func:`joint_groups`, y range :func:`robust_range` widened to the
    limits that lie within one range's width of it; what is cut off is said in the panel (the peak and
    when, the limits outside the axes)."""
    groups = joint_groups(joints)
    fig, axes = plt.subplots(
        len(groups), 1, figsize=(7, 1.2 + 2.3 * len(groups)), sharex=True, squeeze=False
    )
    lim = None if limits is None else np.asarray(limits, float)
    for ax, group in zip(axes[:, 0], groups, strict=True):
        lo, hi = robust_range(tau[:, group])
        span = hi - lo
        notes = []
        for j in group:
            (line,) = ax.plot(t, tau[:, j], lw=1.0, label=joints[j])
            if lim is not None and np.isfinite(lim[j]) and lim[j] > 0:
                for sign in (1.0, -1.0):
                    ax.axhline(sign * lim[j], ls="--", lw=0.8, color=line.get_color())
        if lim is not None:
            gl = lim[group][np.isfinite(lim[group]) & (lim[group] > 0)]
            ends = np.concatenate([gl, -gl])
            near = ends[(ends >= lo - span) & (ends <= hi + span)]
            if near.size:  # limits near the torques: in the axes
                lo, hi = min(lo, near.min() - 0.05 * span), max(hi, near.max() + 0.05 * span)
            off = np.abs(ends[(ends < lo) | (ends > hi)])
            if off.size:
                notes.append(f"limits ±{off.min():.3g}..{off.max():.3g} Nm off the axes")
        peak = np.abs(tau[:, group])
        k = np.unravel_index(np.argmax(peak), peak.shape) if peak.size else None
        if k is not None and not (lo <= tau[k[0], group[k[1]]] <= hi):
            notes.append(
                f"peak {tau[k[0], group[k[1]]]:.3g} Nm at t = {t[k[0]]:.3g} s off the axes"
            )
        ax.set_ylim(lo, hi)
        _mark(ax, windows or [], instants or [])
        ax.set_ylabel("torque [Nm]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, ncol=2, loc="upper right")
        if notes:
            ax.text(0.01, 0.03, "; ".join(notes), transform=ax.transAxes, fontsize=6, color="0.3")
    axes[0, 0].set_title(f"{title}\ncommanded joint torques (dashed: effort limits)")
    axes[-1, 0].set_xlabel("t [s]")
    return fig


def cartesian_error_figure(
    t: np.ndarray,
    errors: dict[str, tuple[np.ndarray, np.ndarray, list[str]]],
    title: str = "",
    windows: list[tuple[float, float]] | None = None,
) -> plt.Figure:
    """One row per Cartesian task: its position error [mm] and orientation error [deg] (the
    rotation vector log3(R_ref R^T), world axes), x/y/z components of the rows the task
    tracks (``errors``: task -> (position error (N, 3) [m], orientation error (N, 3) [rad],
    tracked axes))."""
    fig, axes = plt.subplots(
        len(errors), 2, figsize=(10, 1.2 + 2.2 * len(errors)), sharex=True, squeeze=False
    )
    for row, (name, (dp, dr, tracked)) in zip(axes, errors.items(), strict=True):
        for ax, err, unit, scale, prefix in (
            (row[0], dp, "mm", 1e3, ""),
            (row[1], dr, "deg", 180.0 / np.pi, "r"),
        ):
            shown = [k for k, a in enumerate("xyz") if prefix + a in tracked]
            for k in shown:
                ax.plot(t, scale * err[:, k], lw=1.0, label=f"{'xyz'[k]}")
            if not shown:
                ax.text(0.5, 0.5, "not tracked", ha="center", va="center", transform=ax.transAxes)
            else:
                ax.legend(fontsize=6, loc="upper right")
            kind = "position" if unit == "mm" else "orientation"
            ax.set_ylabel(f"{name}\n{kind} [{unit}]", fontsize=8)
            _mark(ax, windows or [], [])
            ax.grid(alpha=0.3)
    axes[0, 0].set_title(f"{title}\nCartesian position errors (target - frame)", fontsize=9)
    axes[0, 1].set_title("orientation errors log3(R_ref R^T)", fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    return fig


def plot_cartesian_errors(
    t: np.ndarray,
    errors: dict[str, tuple[np.ndarray, np.ndarray, list[str]]],
    out: Path,
    title: str = "",
    windows: list[tuple[float, float]] | None = None,
) -> Path:
    """cartesian_errors.png (:func:`cartesian_error_figure`)."""
    return _save(cartesian_error_figure(t, errors, title, windows), out / "cartesian_errors.png")


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
