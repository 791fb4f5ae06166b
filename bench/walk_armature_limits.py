"""Joint limits while walking an MJCF humanoid with joint armature (issue 21, item 7).

G1's URDF converted to MJCF by MuJoCo (a free joint on the pelvis, unit-less massless
bodies given a tiny inertial so that Pinocchio reads the file), once as is and once with
``armature="0.1"`` on every joint; each walks 6 steps with ``walking.stack`` and the soles
of ``mptc new --base floating``, joint and torque limits on. The armature case runs twice:
with the MuJoCo plant as mptc builds it (Pinocchio keeps the armature, the plant drops it,
item 5) and with the plant given the same armature. Prints one line per case:

    python bench/walk_armature_limits.py
"""

from __future__ import annotations

import os
import sys
import tempfile
import warnings
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).parent))

from _robots import write_mjcf  # noqa: E402

KEYS = ("fell", "qp_failures", "steps_completed", "joint_limits_relaxed")


def g1_mjcf(folder: Path, armature: float | None) -> Path:
    """G1 as an MJCF file in ``folder`` (module docstring, :func:`_robots.write_mjcf`)."""
    from mptc import robots

    return write_mjcf(robots.load("g1"), folder / f"g1_armature_{armature}.xml", armature=armature)


def walk_scenario(robot_file: Path) -> dict:
    """A 6-step walk of the MJCF robot: the starter's soles and the walking stack."""
    import yaml

    from mptc import robots
    from mptc.starter import starter_scenario

    text = starter_scenario("walk", str(robot_file), robots.load(str(robot_file)))
    sc = yaml.safe_load(text)
    sc["tasks"] = []
    sc.pop("duration")
    left, right = (c["name"] for c in sc["contacts"])
    sc["walking"] = {
        "steps": 6,
        "step_length": 0.1,
        "t_ss": 0.6,
        "apex_height": 0.04,
        "left_foot": left,
        "right_foot": right,
        "stack": {"torso": "torso_link"},
    }
    return sc


def run_case(sc: dict, plant_armature: float | None) -> dict:
    from mptc.run import run
    from mptc.scenarios import loader

    build = loader.build_simulator

    def with_armature(*args, **kwargs):
        sim = build(*args, **kwargs)
        sim.model.dof_armature[6:] = plant_armature
        return sim

    if plant_armature is not None:
        loader.build_simulator = with_armature
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            m = run(sc, progress=False, plots=False).metrics
    finally:
        loader.build_simulator = build
    return {k: m[k] for k in (*KEYS, "max_joint_limit_violation_rad")}


def main() -> None:
    folder = Path(tempfile.mkdtemp())
    plain, heavy = g1_mjcf(folder, None), g1_mjcf(folder, 0.1)
    cases = [
        ("no armature", plain, None),
        ("armature 0.1 in the file, plant without (today)", heavy, None),
        ("armature 0.1 in the file and in the plant", heavy, 0.1),
    ]
    for label, path, plant in cases:
        r = run_case(walk_scenario(path), plant)
        print(
            f"{label}: "
            + ", ".join(
                f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in r.items()
            )
        )
        sys.stdout.flush()


if __name__ == "__main__":
    main()
