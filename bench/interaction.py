"""Interaction: panda-wall and panda-grab for MPTC, ID and PD+ (issue 13 item 4).

Runs both scenarios for every controller and condition, prints Markdown tables of the
interaction metrics (metrics.json keys, see docs/logs.md) and, with --img DIR, writes the
figures of the README (DIR/panda-wall.png, DIR/panda-grab.png; nominal runs).

    python bench/interaction.py [--img docs/img]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

from mptc import robots
from mptc.model import LWA
from mptc.run import run

CONTROLLERS = ("mptc", "id", "pdplus")
WALL_CONDITIONS = {
    "nominal": [],
    "plant +20 % mass": ["simulator.plant.mass_scale=1.2"],
    "stiffer wall (timeconst 0.5 ms, 4 substeps)": [
        "simulator.substeps=4",
        "simulator.obstacles.0.timeconst=0.0005",
    ],
    "3 Nm Coulomb joint friction": ["simulator.plant.coulomb_friction=3"],
}
GRAB_CONDITIONS = {"nominal": [], "plant +20 % mass": ["simulator.plant.mass_scale=1.2"]}
HOLD_T = 1.9  # [s] a tick of the grab's hold phase (pull done at 1.0 s, release at 2.0 s)
RELEASE_T = 2.0  # [s] the person lets go
COLORS = {"mptc": "C0", "id": "C1", "pdplus": "C2"}
STYLE = {"mptc": "-", "id": "--", "pdplus": "-."}


def frame_motion(log: dict, frame: str) -> tuple[np.ndarray, np.ndarray]:
    """Position [m] and linear velocity [m/s] (world) of ``frame`` at every logged tick."""
    robot = robots.load("panda")
    data, fid = robot.model.createData(), robot.frame_id(frame)
    pos, vel = [], []
    for q, v in zip(log["q"], log["v"], strict=True):
        pin.forwardKinematics(robot.model, data, q, v)
        pin.updateFramePlacements(robot.model, data)
        pos.append(data.oMf[fid].translation.copy())
        vel.append(pin.getFrameVelocity(robot.model, data, fid, LWA).linear.copy())
    return np.array(pos), np.array(vel)


def hand_error(m: dict, digits: int = 1) -> str:
    """The hand task's final error [mm] ("-" for PD+: one merged task)."""
    err = m["final_task_errors"].get("hand")
    return "-" if err is None else f"{err * 1e3:.{digits}f}"


def wall_row(cond: str, ctl: str, m: dict, log: dict) -> str:
    first = m["first_contact_s"]
    speed = "-"
    if first is not None:
        _, vel = frame_motion(log, "panda_hand")
        speed = f"{np.linalg.norm(vel[int(np.searchsorted(log['t'], first))]):.3f}"
    return (
        f"| {cond} | {ctl} | {first} | {speed} | {m['peak_contact_force_N']:.0f} | "
        f"{m['final_contact_force_N']:.1f} | {m['energy_into_obstacles_J']:.3f} | "
        f"{m['contact_transitions']} | {m['contact_stable']} | "
        f"{m['contact_force_hf_rms_N']:.1f} | {hand_error(m)} |"
    )


def grab_row(cond: str, ctl: str, m: dict, log: dict) -> str:
    i = int(np.searchsorted(log["t"], HOLD_T))
    f = log["grab_force"][i, 0]
    pos = log["grab_pos"][:, 0]
    start = pos[np.isfinite(pos).all(axis=1)][0]
    off = np.linalg.norm((pos[i] - start)[[0, 2]])
    hand, _ = frame_motion(log, "panda_hand")
    after = log["t"] >= RELEASE_T
    undershoot = max(0.0, -float((hand[after, 1] - start[1]).min()))
    return (
        f"| {cond} | {ctl} | {m['peak_grab_force_N']:.1f} | {m['max_grab_displacement_m'] * 1e3:.1f} | "
        f"{f[1]:.1f} | {np.linalg.norm(f[[0, 2]]):.1f} | {off * 1e3:.1f} | "
        f"{undershoot * 1e3:.1f} | {m['energy_into_person_J']:.2f} | {hand_error(m, 3)} |"
    )


def finish(fig, ax, title: str, out: Path) -> None:
    """Grid and legend on every panel, the title (nominal runs), the PNG."""
    import matplotlib.pyplot as plt

    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    fig.suptitle(f"{title} (nominal)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def plot_wall(runs: dict, out: Path) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(14, 3.8))
    for ctl, (m, log) in runs.items():
        t, peak = log["t"], log["obstacle_peak_force"]
        kw = {"color": COLORS[ctl], "ls": STYLE[ctl], "lw": 1.2}
        ax[0].semilogy(t, np.maximum(peak, 0.1), label=ctl, **kw)
        first = m["first_contact_s"]
        win = (t >= first - 0.005) & (t <= first + 0.05)
        ax[1].plot(1e3 * (t[win] - first), peak[win], label=ctl, marker=".", ms=3, **kw)
        pos, _ = frame_motion(log, "panda_hand")
        ax[2].plot(t, pos[:, 0], label=ctl, **kw)
    ax[0].set(xlabel="t [s]", ylabel="peak normal force per period [N]", ylim=(0.5, None))
    ax[0].set_title("contact force on the wall")
    ax[1].set(xlabel="time after first contact [ms]", ylabel="[N]", ylim=(0, 300))
    ax[1].set_title("impact (clipped at 300 N)")
    ax[2].axhline(0.447, color="k", ls=":", lw=1, label="target")
    ax[2].set(xlabel="t [s]", ylabel="hand frame x [m]")
    ax[2].set_title("hand position (wall face at x = 0.40 m)")
    finish(fig, ax, "panda-wall: an unexpected wall stops the hand 9 cm short of its target", out)


def plot_grab(runs: dict, out: Path) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(14, 3.8))
    for ctl, (_, log) in runs.items():
        t = log["t"]
        f = log["grab_force"][:, 0]
        pos = log["grab_pos"][:, 0]
        held = np.isfinite(pos).all(axis=1)
        start = pos[held][0]
        hand, _ = frame_motion(log, "panda_hand")
        d = hand - start
        c = COLORS[ctl]
        off_f = np.linalg.norm(f[:, [0, 2]], axis=1)
        off_d = 1e3 * np.linalg.norm(d[:, [0, 2]], axis=1)
        ax[0].plot(t, f[:, 1], color=c, lw=1.2, label=f"{ctl} F_y")
        ax[0].plot(t, off_f, color=c, lw=1, ls=":", label=f"{ctl} |F_x,z|")
        ax[1].plot(t, 1e3 * d[:, 1], color=c, lw=1.2, label=f"{ctl} y")
        ax[1].plot(t, off_d, color=c, lw=1, ls=":", label=f"{ctl} |x,z|")
        dt = float(np.median(np.diff(t)))
        energy = -np.cumsum(log["grab_power"][:, 0]) * dt
        ax[2].plot(t, energy, color=c, ls=STYLE[ctl], lw=1.2, label=ctl)
    ax[0].set(xlabel="t [s]", ylabel="[N]")
    ax[0].set_title("person's force on the hand")
    ax[1].set(xlabel="t [s]", ylabel="[mm]")
    ax[1].set_title("hand displacement from where it was grabbed")
    ax[2].set(xlabel="t [s]", ylabel="[J]")
    ax[2].set_title("energy into the person (-int F.v dt)")
    finish(fig, ax, "panda-grab: pulled 15 cm sideways at 0.5-1.0 s, held, let go at 2.0 s", out)


def run_all(scenario: str, conditions: dict, row) -> tuple[list[str], dict]:
    """Table rows of every condition x controller, and the nominal runs by controller."""
    rows, nominal = [], {}
    for cond, overrides in conditions.items():
        for ctl in CONTROLLERS:
            res = run(scenario, ctl, progress=False, plots=False, overrides=overrides)
            rows.append(row(cond, ctl, res.metrics, res.log))
            if cond == "nominal":
                nominal[ctl] = (res.metrics, res.log)
            print(f"{scenario} {cond} {ctl} done", file=sys.stderr)
    return rows, nominal


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--img", default=None, help="folder for panda-wall.png / panda-grab.png")
    args = ap.parse_args()
    wall, nominal_wall = run_all("panda-wall", WALL_CONDITIONS, wall_row)
    grab, nominal_grab = run_all("panda-grab", GRAB_CONDITIONS, grab_row)
    print(
        "| condition | controller | first contact [s] | hand speed then [m/s] | peak contact "
        "force [N] | final contact force [N] | energy into the wall [J] | transitions after "
        "first contact | stable | force > 20 Hz, rms [N] | final hand error [mm] |"
    )
    print("|---" * 11 + "|")
    print("\n".join(wall))
    print()
    print(
        f"| condition | controller | peak force [N] | max displacement [mm] | F_y at {HOLD_T} s "
        f"[N] | off-axis force at {HOLD_T} s [N] | off-axis displacement at {HOLD_T} s [mm] | "
        "undershoot after release [mm] | energy into the person [J] | final hand error [mm] |"
    )
    print("|---" * 10 + "|")
    print("\n".join(grab))
    if args.img:
        img = Path(args.img)
        img.mkdir(parents=True, exist_ok=True)
        plot_wall(nominal_wall, img / "panda-wall.png")
        plot_grab(nominal_grab, img / "panda-grab.png")
        print(f"\nwrote {img / 'panda-wall.png'} and {img / 'panda-grab.png'}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
