"""`mptc new` starters on every fixed-base robot example-robot-data ships (issue 11, item 4).

For each robot file: write the starter (``mptc new``), ``mptc check`` it (StabilityWarning
lines), check it again with every task's damping raised tenfold (``damping_ratio`` 1 -> 10),
and run it for 2 s with the Pinocchio simulator. Prints a Markdown table (the README's):

    python bench/starter_robots.py            # all robots (~2 min on one core)
    python bench/starter_robots.py panda z1   # the files whose name contains these words

The robots: the example-robot-data loaders that build their URDF without a free flyer
(arms, a finger, hands, pendulums; Tiago's loader keeps its mobile base fixed), i.e. every
file of :data:`FIXED_BASE_FILES`; the floating-base robots (humanoids, quadrupeds, drones)
need contacts and are not `mptc new` fixed-base starters.
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
import tempfile
import time
import warnings
from pathlib import Path

# one BLAS thread: on a shared machine OpenBLAS's threads make a 100x100 eig 40x slower
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

#: example-robot-data files (relative to mptc.robots.robots_dir()) loaded with a fixed base
FIXED_BASE_FILES = [
    "asr_twodof_description/urdf/TwoDofs.urdf",
    "allegro_hand_description/urdf/allegro_left_hand.urdf",
    "allegro_hand_description/urdf/allegro_right_hand.urdf",
    "baxter_description/urdf/baxter.urdf",
    "double_pendulum_description/urdf/double_pendulum.urdf",
    "double_pendulum_description/urdf/double_pendulum_continuous.urdf",
    "double_pendulum_description/urdf/double_pendulum_simple.urdf",
    "finger_edu_description/robots/finger_edu.urdf",
    "kinova_description/robots/kinova.urdf",
    "panda_description/urdf/panda.urdf",
    "panda_description/urdf/panda_collision.urdf",
    "so_arm_description/urdf/so100.urdf",
    "so_arm_description/urdf/so101.urdf",
    "talos_data/robots/talos_left_arm.urdf",
    "tiago_description/robots/tiago.urdf",
    "tiago_description/robots/tiago_dual.urdf",
    "tiago_description/robots/tiago_no_hand.urdf",
    "tiago_pro_description/robots/tiago_pro.urdf",
    "ur_description/urdf/ur3.urdf",
    "ur_description/urdf/ur3_gripper.urdf",
    "ur_description/urdf/ur3_joint_limited_robot.urdf",
    "ur_description/urdf/ur3_robot.urdf",
    "ur_description/urdf/ur5_gripper.urdf",
    "ur_description/urdf/ur5_joint_limited_robot.urdf",
    "ur_description/urdf/ur5_robot.urdf",
    "ur_description/urdf/ur10_joint_limited_robot.urdf",
    "ur_description/urdf/ur10_robot.urdf",
    "xarm_description/urdf/xarm7.urdf",
    "z1_description/urdf/z1.urdf",
]

#: the built-in fixed-base robots, checked the same way
BUILTIN = ["panda", "ur5", "talos_left_leg"]


def _warnings(path: Path, overrides: list[str]) -> list[str]:
    """The StabilityWarning texts of ``mptc check`` on the file."""
    from mptc.gains import scenario_stability
    from mptc.scenarios import loader

    sc, file = loader.load(str(path), overrides)
    return [r.warning for r in scenario_stability(loader.build(sc, file)) if r.warning]


def evaluate(robot: str, duration: float = 2.0, folder: Path | None = None) -> dict:
    """One robot (a built-in name or a file): its starter, checks and a ``duration`` run.

    Keys: ``robot``, ``nv``, ``frame``, ``axes``, ``K_tip``, ``K_posture``, ``goal_m`` (the
    tip's move [m]), ``warnings``
    (of the starter), ``warnings_10x_damping``, ``diverged``, ``diverged_at_s``,
    ``final_task_errors``, ``max_speed`` [rad/s], ``finite``, ``seconds``, or ``skipped``
    (the reason) when the file cannot be loaded."""
    from mptc import robots
    from mptc.errors import MptcError
    from mptc.run import run
    from mptc.starter import starter_scenario
    from mptc.starter_design import design_starter

    try:
        model = robots.load(robot)
    except MptcError as exc:  # a file Pinocchio cannot load: its reason, without the folder
        why = str(exc).splitlines()[0].replace(f"{robots.robots_dir()}/", "")
        return {"robot": robot, "skipped": why[:160]}
    folder = Path(tempfile.mkdtemp()) if folder is None else folder
    name = Path(robot).stem
    path = folder / f"{name}.yaml"
    path.write_text(starter_scenario(name, robot, model))
    design = design_starter(robots.load(robot))
    t0 = time.perf_counter()
    out: dict = {
        "robot": robot,
        "nv": model.nv,
        "frame": design.frame,
        "axes": "".join(design.axes),
        "K_tip": design.K_tip,
        "K_posture": design.K_posture,
        "goal_m": design.goal_m,
        "warnings": _warnings(path, []),
        "warnings_10x_damping": _warnings(
            path, ["tasks.0.damping_ratio=10", "tasks.1.damping_ratio=10"]
        ),
    }
    with warnings.catch_warnings(), contextlib.redirect_stderr(io.StringIO()):
        warnings.simplefilter("ignore")
        res = run(str(path), progress=False, plots=False, overrides=[f"duration={duration}"])
    v = res.log["v"]
    out.update(
        diverged=bool(res.metrics["diverged"]),
        diverged_at_s=res.metrics["diverged_at_s"],
        final_task_errors=res.metrics["final_task_errors"],
        max_speed=float(np.abs(v).max()) if v.size else float("nan"),
        finite=bool(np.isfinite(res.log["q"]).all() and np.isfinite(v).all()),
        duration_s=res.metrics["duration_s"],
        seconds=time.perf_counter() - t0,
    )
    return out


def table(rows: list[dict]) -> str:
    """The README's Markdown table of :func:`evaluate` rows."""
    lines = [
        "| robot | nv | tip frame (axes) | K tip [N/m] | K posture [Nm/rad] | check | "
        "check, damping x10 | 2 s run | tip move, final error [mm] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        name = Path(r["robot"]).name
        if "skipped" in r:
            lines.append(f"| {name} | - | - | - | - | skipped: {r['skipped']} | - | - | - |")
            continue
        check = "ok" if not r["warnings"] else f"{len(r['warnings'])} warning(s)"
        x10 = f"{len(r['warnings_10x_damping'])} warning(s)" if r["warnings_10x_damping"] else "ok"
        ran = "diverged" if r["diverged"] else f"ok ({r['duration_s']:g} s)"
        lines.append(
            f"| {name} | {r['nv']} | {r['frame']} ({r['axes']}) | {r['K_tip']:.3g} | "
            f"{r['K_posture']:.3g} | {check} | {x10} | {ran} | "
            f"{1e3 * r['goal_m']:.3g}, {1e3 * r['final_task_errors']['tip']:.2g} |"
        )
    return "\n".join(lines)


def main(argv: list[str]) -> None:
    from mptc import robots

    root = robots.robots_dir()
    chosen = [str(root / f) for f in FIXED_BASE_FILES] + BUILTIN
    if argv:
        chosen = [c for c in chosen if any(a in Path(c).name for a in argv)]
    rows = []
    for robot in chosen:
        r = evaluate(robot)
        rows.append(r)
        print(f"{Path(robot).name}: {r.get('seconds', 0):.1f} s", file=sys.stderr)
    print(table(rows))


if __name__ == "__main__":
    main(sys.argv[1:])
