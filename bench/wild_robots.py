"""Robots from files that no built-in scenario uses, through `mptc run` (issue 21, "What it must show").

Each robot file (URDF of example-robot-data, or an MJCF written here by converting a URDF
with MuJoCo) gets its scenario the way a new user writes it: ``mptc new NAME --robot FILE
--base floating`` (the starter, docs/starters.md), then, as written,

* **stand** -- ``mptc run FILE --controller mptc,id --set duration=10`` (the file's own
  torque and joint limits on);
* **walk** (two humanoids) -- the starter with its ``tasks`` replaced by a ``walking``
  section of six steps with ``walking.stack`` (docs/scenarios.md, "Walking any humanoid",
  as ``g1-walk``), the starter's soles as ``left_foot`` / ``right_foot``;
* **push** (one quadruped) -- the starter with an ``external_wrench`` event on the base
  (docs/scenarios.md, "Events"): a frontal push of :data:`PUSH_DV` m/s (impulse / mass).

Every number is read from the runs' metrics.json. Writes ``bench/results/wild_robots.json``
(raw rows, the commit) and ``bench/results/wild_robots.md`` (the README table):

    python bench/wild_robots.py                  # everything (~10 min on one core)
    python bench/wild_robots.py --only a1,go1    # robots whose label contains these
    python bench/wild_robots.py --keep DIR       # keep the scenario files and runs in DIR

The MJCF files: MuJoCo reads the URDF (mptc's own reader, ``parse_source``: package paths
resolved), a free joint is put on the root body, bodies without an inertial get a tiny one
(Pinocchio needs one), and ``MjSpec.to_xml`` writes the file (meshes referenced where
example-robot-data has them, so the file stays a few kB). A keyframe ``stand`` is added
where :data:`ROBOTS` gives joint angles: the starter then writes ``reference: keyframe
stand``.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import yaml

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).parent))

from _robots import METRIC_KEYS, write_mjcf  # noqa: E402
from floating_starters import _commit, mptc_cli, run_metrics  # noqa: E402

#: the metrics.json keys of the table
KEYS = METRIC_KEYS
#: the walks' extra keys
WALK_KEYS = ("steps_completed", "steps_planned", "joint_limits_relaxed")
CONTROLLERS = ("mptc", "id")
#: [s] the stand runs
STAND_S = 10.0
#: [m/s] the push: the base's velocity change (impulse over the robot's mass), frontal
PUSH_DV = 0.5
#: [s] the push starts at / lasts; the push run lasts
PUSH_AT, PUSH_FOR, PUSH_RUN_S = 1.0, 0.1, 4.0
#: G1's standing knee bend (hip pitch, knee, ankle pitch [rad]): the MJCF G1's keyframe
G1_STAND = {"hip_pitch": -0.3, "knee": 0.6, "ankle_pitch": -0.3}


@dataclass
class Robot:
    """One row: ``label``, ``kind`` (humanoid / quadruped), the example-robot-data URDF
    ``rel``, ``mjcf`` (convert it), the MJCF keyframe ``stand`` joint angles, and the walk
    (``torso`` frame and ``walking`` keys) or ``push``."""

    label: str
    kind: str
    rel: str
    mjcf: bool = False
    keyframe: dict[str, float] = field(default_factory=dict)
    torso: str | None = None
    walking: dict = field(default_factory=dict)
    push: bool = False


def _g1_keyframe() -> dict[str, float]:
    return {f"{s}_{j}_joint": x for s in ("left", "right") for j, x in G1_STAND.items()}


def _go1_keyframe() -> dict[str, float]:
    """go1.srdf's ``standing`` posture (thighs 0.8, calves -1.853 rad) as keyframe angles."""
    legs = ("FL", "FR", "RL", "RR")
    return {f"{leg}_{j}_joint": x for leg in legs for j, x in (("thigh", 0.8), ("calf", -1.853))}


#: no built-in scenario uses these files (src/mptc/robots.py: talos_reduced, g1_29dof,
#: romeo_small, solo12, go2, panda, ur5)
ROBOTS = [
    Robot(
        "Talos full v2",
        "humanoid",
        "talos_data/robots/talos_full_v2.urdf",
        torso="torso_2_link",
        walking={"step_length": 0.15, "t_ss": 0.8, "t_ds": 0.12, "apex_height": 0.05},
    ),
    Robot(
        "G1 with hands",
        "humanoid",
        "g1_description/urdf/g1_29dof_with_hand_rev_1_0.urdf",
        torso="torso_link",
        walking={"step_length": 0.1, "t_ss": 0.6, "t_ds": 0.12, "apex_height": 0.04},
    ),
    Robot(
        "G1 with hands (MJCF, keyframe)",
        "humanoid",
        "g1_description/urdf/g1_29dof_with_hand_rev_1_0.urdf",
        mjcf=True,
        keyframe=_g1_keyframe(),
    ),
    Robot(
        "Talos full v2 box (MJCF)",
        "humanoid",
        "talos_data/robots/talos_full_v2_box.urdf",
        mjcf=True,
    ),
    Robot("A1", "quadruped", "a1_description/urdf/a1.urdf", push=True),
    Robot("ANYmal C", "quadruped", "anymal_c_simple_description/urdf/anymal.urdf"),
    Robot("HyQ", "quadruped", "hyq_description/robots/hyq_no_sensors.urdf"),
    Robot("Laikago", "quadruped", "laikago_description/urdf/laikago.urdf"),
    Robot("Go1 (MJCF)", "quadruped", "go1_description/urdf/go1.urdf", mjcf=True),
    Robot(
        "Go1 (MJCF, keyframe)",
        "quadruped",
        "go1_description/urdf/go1.urdf",
        mjcf=True,
        keyframe=_go1_keyframe(),
    ),
]


# ------------------------------------------------------------------------- files
def to_mjcf(rel: str, folder: Path, keyframe: dict[str, float]) -> Path:
    """The URDF ``rel`` of example-robot-data as an MJCF file in ``folder``
    (:func:`_robots.write_mjcf`); inertias MuJoCo refuses are made physical first (the
    written file then needs no repair key)."""
    from mptc import robots

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "inertias of ... made physical"
        urdf = robots.read_file(
            robots.robots_dir() / rel, floating_base=True, repair_inertias=True, mujoco=True
        )
    path = folder / f"{Path(rel).stem.replace('.', '_')}.xml"
    return write_mjcf(urdf, path, keyframe=keyframe)


def robot_file(r: Robot, folder: Path) -> Path:
    from mptc import robots

    return to_mjcf(r.rel, folder, r.keyframe) if r.mjcf else robots.robots_dir() / r.rel


def _slug(r: Robot) -> str:
    return "".join(c if c.isalnum() else "_" for c in r.label.lower()).strip("_")


def starter(r: Robot, file: Path, folder: Path) -> Path:
    """``mptc new`` for the robot file: the path of the scenario it wrote."""
    name = _slug(r)
    res = mptc_cli("new", name, "--robot", str(file), "--base", "floating", "--force", cwd=folder)
    if res.returncode != 0:
        raise RuntimeError(f"mptc new {name}: {res.stderr.strip().splitlines()[-1]}")
    return folder / f"{name}.yaml"


def walk_file(r: Robot, stand: Path) -> Path:
    """The starter with its tasks replaced by a six-step ``walking`` section."""
    sc = yaml.safe_load(stand.read_text())
    names = [c.get("name", c["frame"]) for c in sc["contacts"]]
    left = next(n for n in names if "left" in n.lower() or n.lower().startswith("l"))
    right = next(n for n in names if n != left)
    for key in ("tasks", "duration"):
        sc.pop(key)
    sc["name"] = f"{sc['name']}-walk"
    sc["description"] = "The starter's robot and soles walking six steps with walking.stack."
    sc["walking"] = {
        "steps": 6,
        **r.walking,
        "left_foot": left,
        "right_foot": right,
        "stack": {"torso": r.torso},
    }
    path = stand.with_name(f"{stand.stem}-walk.yaml")
    path.write_text(yaml.safe_dump(sc, sort_keys=False))
    return path


def push_file(stand: Path, mass: float) -> Path:
    """The starter with a frontal push of :data:`PUSH_DV` on its base task's frame."""
    sc = yaml.safe_load(stand.read_text())
    base = next(t["frame"] for t in sc["tasks"] if t["name"] == "base")
    force = mass * PUSH_DV / PUSH_FOR
    sc["name"], sc["duration"] = f"{sc['name']}-push", PUSH_RUN_S
    sc["description"] = f"The starter's robot standing, its base pushed {PUSH_DV} m/s frontally."
    sc["events"] = [
        {
            "type": "external_wrench",
            "name": "push",
            "start": PUSH_AT,
            "end": PUSH_AT + PUSH_FOR,
            "frame": base,
            "wrench": [round(force, 1), 0.0, 0.0, 0.0, 0.0, 0.0],
        }
    ]
    path = stand.with_name(f"{stand.stem}-push.yaml")
    path.write_text(yaml.safe_dump(sc, sort_keys=False))
    return path


# ------------------------------------------------------------------------- runs
def run_both(path: Path, out: Path, *extra: str) -> dict[str, dict]:
    """``mptc run PATH --controller mptc,id --out OUT`` and each controller's metrics.json."""
    stem = yaml.safe_load(path.read_text())["name"]
    run_metrics(path, out, "--controller", ",".join(CONTROLLERS), *extra, written="comparison.json")
    return {c: json.loads((out / f"{stem}-{c}" / "metrics.json").read_text()) for c in CONTROLLERS}


def _pick(m: dict, keys: tuple[str, ...]) -> dict:
    return {k: m.get(k) for k in keys}


def evaluate(r: Robot, folder: Path) -> dict:
    """One robot: its files and runs (module docstring), the row of the JSON."""
    import pinocchio as pin

    from mptc import robots

    file = robot_file(r, folder)
    row: dict = {"robot": r.label, "kind": r.kind, "format": "MJCF" if r.mjcf else "URDF"}
    row["file"] = f"{r.rel} (converted)" if r.mjcf else r.rel
    stand = starter(r, file, folder)
    text = stand.read_text()
    row["scenario"] = stand.name
    row["repair_inertias"] = "repair_inertias: true" in text
    row["reference"] = next(
        (ln.split(":", 1)[1].strip() for ln in text.splitlines() if ln.startswith("  reference:")),
        "flat feet (starter)",
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = robots.load(str(file), floating_base=True)
    row["nv"], row["mass_kg"] = model.nv, float(pin.computeTotalMass(model.model))
    runs = run_both(stand, folder / f"{stand.stem}-runs", "--set", f"duration={STAND_S}")
    row["stand"] = {c: _pick(m, (*KEYS, "duration_s")) for c, m in runs.items()}
    if r.torso is not None:
        walk = walk_file(r, stand)
        runs = run_both(walk, folder / f"{walk.stem}-runs")
        row["walk_scenario"] = walk.name
        row["walk"] = {c: _pick(m, (*KEYS, *WALK_KEYS)) for c, m in runs.items()}
    if r.push:
        push = push_file(stand, row["mass_kg"])
        runs = run_both(push, folder / f"{push.stem}-runs")
        row["push_scenario"] = push.name
        row["push_Ns"] = row["mass_kg"] * PUSH_DV
        row["push"] = {c: _pick(m, KEYS) for c, m in runs.items()}
    return row


# ------------------------------------------------------------------------- table
def _g(x: object) -> str:
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float):
        return "0" if abs(x) < 5e-7 else format(x, ".2g")
    return str(x)


def _cell(runs: dict, key: str) -> str:
    return " / ".join(_g(runs[c].get(key)) for c in CONTROLLERS)


def _fell(runs: dict) -> str:
    return " / ".join(
        "diverged" if runs[c].get("diverged") else _g(runs[c].get("fell")) for c in CONTROLLERS
    )


def table(rows: list[dict]) -> str:
    """The Markdown table (each cell: MPTC / ID)."""
    head = (
        "| robot | file | base posture | run | fell | QP failures | max CoM error [m] "
        "| torque over limit [Nm] | joint-limit violation [rad] |"
    )
    lines = [head, "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['robot']} | {r['file']} | | cannot: {r['error']} | | | | | |")
            continue
        file = f"{r['format']}: `{Path(r['file'].split(' ')[0]).name}`"
        file += " (converted)" if r["format"] == "MJCF" else ""
        file += ", repair_inertias" if r["repair_inertias"] else ""
        runs = [("stand 10 s", r["stand"])]
        if "walk" in r:
            w = r["walk"]
            steps = " / ".join(
                f"{w[c].get('steps_completed')}/{w[c].get('steps_planned')}" for c in CONTROLLERS
            )
            runs.append((f"walk 6 steps (steps {steps})", w))
        if "push" in r:
            runs.append((f"push {r['push_Ns']:.1f} Ns frontal", r["push"]))
        for i, (what, m) in enumerate(runs):
            first = i == 0
            lines.append(
                f"| {r['robot'] if first else ''} | {file if first else ''} | "
                f"{r['reference'] if first else ''} | {what} | {_fell(m)} | "
                f"{_cell(m, 'qp_failures')} | {_cell(m, 'max_com_error_m')} | "
                f"{_cell(m, 'max_torque_over_limit_Nm')} | "
                f"{_cell(m, 'max_joint_limit_violation_rad')} |"
            )
    return "\n".join(lines)


def main(argv: list[str]) -> None:
    import argparse

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--only", default="", help="comma list: robots whose label contains one")
    p.add_argument("--keep", default=None, help="folder for the files and runs (default: temp)")
    p.add_argument("--out", default=str(Path(__file__).parent / "results" / "wild_robots"))
    p.add_argument("--update", action="store_true", help="keep the other robots' rows of OUT.json")
    args = p.parse_args(argv)
    words = [w.lower() for w in args.only.split(",") if w]
    chosen = [r for r in ROBOTS if not words or any(w in r.label.lower() for w in words)]
    folder = Path(args.keep or tempfile.mkdtemp(prefix="wild_robots_"))
    folder.mkdir(parents=True, exist_ok=True)
    rows = []
    for r in chosen:
        try:
            rows.append(evaluate(r, folder))
        except RuntimeError as exc:  # the table says which step failed and why
            rows.append({"robot": r.label, "file": r.rel, "error": str(exc)[:300]})
        print(f"{r.label}: {'error' if 'error' in rows[-1] else 'done'}", file=sys.stderr)
    commit = _commit()
    out = Path(args.out)
    if args.update and out.with_suffix(".json").is_file():
        old = json.loads(out.with_suffix(".json").read_text())["rows"]
        new = {r["robot"]: {**r, "commit": commit} for r in rows}
        known = {r["robot"]: r for r in old} | new
        rows = [known[r.label] for r in ROBOTS if r.label in known]
    md = table(rows)
    out.with_suffix(".json").write_text(
        json.dumps({"commit": commit, "folder": str(folder), "rows": rows}, indent=1)
    )
    out.with_suffix(".md").write_text(
        f"Measured at {commit} (`python bench/wild_robots.py`); each cell MPTC / ID.\n\n{md}\n"
    )
    print(md)


if __name__ == "__main__":
    main(sys.argv[1:])
