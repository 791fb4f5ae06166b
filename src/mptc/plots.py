"""PNG plots in the style of the paper's figures (matplotlib, no display needed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mptc.extras import needs

with needs("cli"):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt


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

    fig, ax = plt.subplots(figsize=(7, 3.6))
    for j, name in enumerate(joints):
        ax.plot(t, log["tau_cmd"][:, j], lw=1.0, label=name)
    _mark(ax, windows, instants)
    ax.set(xlabel="t [s]", ylabel="commanded torque [Nm]", title=f"{title}\ntorques")
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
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

    fig, ax = plt.subplots(figsize=(7, 3.6))
    ax.plot(t, log["tau_cmd"], lw=0.7)
    _mark(ax, windows, [])
    ax.set(xlabel="t [s]", ylabel="joint torque [Nm]", title=f"{title}\ncommanded joint torques")
    ax.grid(alpha=0.3)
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
        c, s_ = np.cos(fs.yaw), np.sin(fs.yaw)
        pts = corners @ np.array([[c, s_], [-s_, c]]) + fs.position[:2]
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


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
