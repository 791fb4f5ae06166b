"""PNG plots in the style of the paper's figures (matplotlib, no display needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def _mark(ax: plt.Axes, windows: list[tuple[float, float]], instants: list[float]) -> None:
    for a, b in windows:
        ax.axvspan(a, b, color="0.9", zorder=0)
    for t in instants:
        ax.axvline(t, color="0.6", lw=0.8, ls=":", zorder=0)


def plot_run(log: dict, names: dict, out: Path, title: str = "",
             windows: list[tuple[float, float]] | None = None,
             instants: list[float] | None = None) -> list[Path]:
    """joints.png (angles vs references), lyapunov.png (V, psi_k V_k; rates), torques.png."""
    windows, instants = windows or [], instants or []
    t = log["t"]
    joints = [str(j) for j in names["joint_names"]]
    tasks = [str(n) for n in names["task_names"]]
    psi = np.asarray(names["psi"], float)
    nb = log["q"].shape[1] - log["joint_ref"].shape[1]
    files = []

    fig, ax = plt.subplots(figsize=(7, 4.2))
    for j, name in enumerate(joints):
        line, = ax.plot(t, log["q"][:, nb + j], lw=1.2, label=name)
        if np.isfinite(log["joint_ref"][:, j]).any():
            ax.plot(t, log["joint_ref"][:, j], ls="--", lw=1.0, color=line.get_color())
    _mark(ax, windows, instants)
    ax.set(xlabel="t [s]", ylabel="joint angle [rad]", title=f"{title}\njoint angles (dashed: references)")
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


def plot_comparison(runs: list[tuple[str, dict, dict]], out: Path, title: str = "") -> Path:
    """Side-by-side V(t) and joint errors of several runs: (label, log, names) each."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for label, log, _names in runs:
        axes[0].semilogy(log["t"], np.maximum(log["V"], 1e-12), lw=1.3, label=label)
        axes[1].semilogy(log["t"], np.maximum(np.abs(log["Vdot_cmd_err"]), 1e-16), lw=1.0, label=label)
    axes[0].set(xlabel="t [s]", ylabel="V [J]", title="overall Lyapunov value V")
    axes[1].set(xlabel="t [s]", ylabel="|Vdot_cmd_err| [W]", title="commanded Lyapunov rate error (eq. 29)")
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
