"""The model-error campaign set of issue 18 (items 5 and 6): three robots, six tasks, each
plant error alone and all together, MPTC against ID at matched closed-loop impedance.

The files ``model-errors-<task>-<arm>.yaml`` next to this module are *generated* from the
tables below (``python -m mptc.campaigns.model_errors`` rewrites them;
``tests/test_campaigns_design.py`` fails when a file and this module disagree), so the arms of
every robot are built by one rule and cannot drift apart:

* tasks (:data:`TASKS`): talos-stand, talos-walk, g1-stand, g1-walk, go2-stand, go2-push
  (go2-push's own ``push_test`` series is replaced by the campaign's push);
* arms (:data:`ARMS`): one error type alone (``links``, ``delay``, ``bandwidth``,
  ``offset``, ``friction``, ``noise``, ``ground``, ``push``) and every type at once (``all``,
  twice: seeds ``all`` and ``all-seed2``, the replicate of the primary comparisons);
* variants: ``mptc``, ``id`` and, on the walks, ``hybrid`` (the scenario's own laws, the
  paper's Sec. V-B stack: MPTC feet, ID for the rest). Every ``id_gains`` of the scenario is
  dropped for every variant (:func:`matched_edits`), so each ID task gets kp = Lambda_k^-1 K,
  kd = Lambda_k^-1 D at the first state (:meth:`mptc.laws.IDLaw.match_gains`): MPTC and ID
  start at the same closed-loop impedance (``mptc sweep gains CAMPAIGN`` writes it down);
* primary comparisons: the survival of ``id`` (and ``hybrid``) against ``mptc``.

Magnitudes scale with the robot (Talos 90 kg, G1 33 kg, Go2 15 kg): :class:`Robot`. The
G1's pushes and bandwidth grid are milder than a scaling from Talos would give: with the
first levels every error at once felled it under both controllers; pilot trials put its
``all`` arms at 50-70 % survival (docs/sweep.md, "The G1 levels, and why"). The second
fair-gains arm (each controller tuned alike) is made from any of these files by
``mptc sweep tune`` (:mod:`mptc.sweep.tune`).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

#: the error types of issue 18 item 5, in table order
ERROR_TYPES = ("links", "delay", "bandwidth", "offset", "friction", "noise", "ground", "push")

#: trials per variant: each error alone, and the all-together arms (the headline comparisons)
TRIALS_ALONE = 100
TRIALS_ALL = 200

#: the measured wall time of one full-length trial [s] per task (smoke runs of the ``all`` arms
#: and replays of single trials, 1 worker, this 2-core machine under load from other sessions,
#: load average 3-4; MPTC and ID averaged; docs/sweep.md "The model-error campaign set")
SECONDS_PER_TRIAL: dict[str, float] = {
    "talos-stand": 18.0,  # 4 s: MPTC ~15, ID ~21
    "talos-walk": 32.0,  # ~8.3 s: MPTC ~36, hybrid ~25
    "g1-stand": 9.0,  # 4 s
    "g1-walk": 25.0,  # ~6.9 s: hybrid ~14-20, MPTC ~30-50
    "go2-stand": 5.5,  # 4 s
    "go2-push": 3.3,  # 3 s
}


@dataclass(frozen=True)
class Robot:
    """What the arms of one robot perturb, and how much."""

    links: tuple[str, ...]  # the heavy links whose mass, inertia and CoM are wrong
    com_offset: float  # [m] largest CoM offset of each link (uniform length, random direction)
    leg_joints: tuple[str, ...]  # per-joint friction and torque offsets
    coulomb: float  # [Nm] per-joint Coulomb friction up to
    viscous: float  # [Nms/rad] per-joint viscous friction up to
    offset: float  # [Nm] std of the per-joint torque offset (clipped at 2.5 std)
    push_frame: str
    #: [Hz] the actuator bandwidth grid (5 levels: co-prime with the 4 delays)
    bandwidth: tuple[float, ...] = (10.0, 20.0, 40.0, 80.0, 160.0)


def _legs(fmt: str, names: list[str]) -> tuple[str, ...]:
    return tuple(fmt.format(side=s, name=n) for s in ("left", "right") for n in names)


TALOS = Robot(
    links=("base_link", "torso_2_link", "leg_left_3_link", "leg_right_3_link",
           "leg_left_4_link", "leg_right_4_link"),
    com_offset=0.02,
    leg_joints=_legs("leg_{side}_{name}_joint", ["1", "2", "3", "4", "5", "6"]),
    coulomb=3.0, viscous=1.0, offset=2.0, push_frame="base_link",
)  # fmt: skip
G1 = Robot(
    links=("pelvis", "torso_link", "left_hip_yaw_link", "right_hip_yaw_link",
           "left_knee_link", "right_knee_link"),
    com_offset=0.01,
    leg_joints=_legs("{side}_{name}_joint", ["hip_pitch", "hip_roll", "hip_yaw", "knee",
                                             "ankle_pitch", "ankle_roll"]),
    coulomb=1.0, viscous=0.3, offset=0.7, push_frame="pelvis",
    bandwidth=(20.0, 40.0, 80.0, 160.0, 320.0),  # 10 Hz alone felled MPTC (docs/sweep.md)
)  # fmt: skip
GO2 = Robot(
    links=("base", "FL_thigh", "FR_thigh", "RL_thigh", "RR_thigh"),
    com_offset=0.01,
    leg_joints=tuple(f"{leg}_{j}_joint" for leg in ("FL", "FR", "RL", "RR")
                     for j in ("hip", "thigh", "calf")),
    coulomb=0.5, viscous=0.1, offset=0.3, push_frame="base",
)  # fmt: skip


@dataclass(frozen=True)
class Task:
    """One robot's task: its scenario, the edits that shorten it, its push window and force."""

    scenario: str
    robot: Robot
    duration: float | None  # [s]; None: the scenario's (a walk ends with its steps)
    push_start: tuple[float, float]  # [s]
    push_force: tuple[float, float]  # [N] for 0.1 s
    walk: bool = False
    set: tuple[str, ...] = field(default=())


TASKS: dict[str, Task] = {
    "talos-stand": Task("talos-stand", TALOS, 4.0, (1.0, 2.5), (100.0, 500.0)),
    "talos-walk": Task("talos-walk", TALOS, None, (1.5, 6.0), (50.0, 250.0), True,
                       ("walking.steps=6",)),
    # G1: 40-200 N / 20-100 N felled it under nearly every push (pilot: docs/sweep.md)
    "g1-stand": Task("g1-stand", G1, 4.0, (1.0, 2.5), (10.0, 60.0)),
    "g1-walk": Task("g1-walk", G1, None, (1.0, 4.0), (10.0, 50.0), True),
    "go2-stand": Task("go2-stand", GO2, 4.0, (1.0, 2.5), (20.0, 160.0)),
    "go2-push": Task("go2-push", GO2, 3.0, (0.8, 1.8), (40.0, 200.0), False, ("push_test=null",)),
}  # fmt: skip

#: the arms: an error type alone, or all of them ("all", "all-seed2")
ARMS = (*ERROR_TYPES, "all", "all-seed2")


def error_type(key: str) -> str:
    """The error type (:data:`ERROR_TYPES`) a perturbation or ``set`` key belongs to."""
    if key.startswith("simulator.plant.links."):
        return "links"
    if key == "simulator.plant.torque_delay":
        return "delay"
    if key == "simulator.plant.actuator_bandwidth":
        return "bandwidth"
    if key.startswith("simulator.plant.torque_offset"):
        return "offset"
    if key.startswith(("simulator.plant.coulomb_friction", "simulator.plant.viscous_friction")):
        return "friction"
    if key.startswith("simulator.sensor_noise."):
        return "noise"
    if key.startswith("simulator.ground."):
        return "ground"
    if key == "push":
        return "push"
    raise ValueError(f"{key!r} is no error type of the model-error campaigns")


def errors_of(kind: str, robot: Robot) -> tuple[dict[str, Any], list[str]]:
    """The perturbations and the fixed ``set`` edits of one error type (no push: see
    :func:`campaign`)."""
    r = robot
    if kind == "links":  # each link lighter or heavier and its CoM off, each its own draw
        p: dict[str, Any] = {}
        for link in r.links:
            p[f"simulator.plant.links.{link}.mass_scale"] = {"uniform": [0.8, 1.2]}
            p[f"simulator.plant.links.{link}.inertia_scale"] = {"uniform": [0.7, 1.3]}
            p[f"simulator.plant.links.{link}.com_offset"] = {
                "magnitude": {"uniform": [0.0, r.com_offset]},
                "direction": "sphere",
            }
        return p, []
    if kind == "delay":
        return {"simulator.plant.torque_delay": {"grid": [0.0, 0.001, 0.002, 0.003]}}, []
    if kind == "bandwidth":
        return {"simulator.plant.actuator_bandwidth": {"grid": list(r.bandwidth)}}, []
    if kind == "offset":
        lim = round(2.5 * r.offset, 6)
        return {f"simulator.plant.torque_offset.{j}": {"normal": [0.0, r.offset], "min": -lim,
                                                       "max": lim}
                for j in r.leg_joints}, []  # fmt: skip
    if kind == "friction":
        p = {}
        for j in r.leg_joints:
            p[f"simulator.plant.coulomb_friction.{j}"] = {"uniform": [0.0, r.coulomb]}
            p[f"simulator.plant.viscous_friction.{j}"] = {"uniform": [0.0, r.viscous]}
        return p, []
    if kind == "noise":
        return {
            "simulator.sensor_noise.q": {"uniform": [0.0, 0.002]},  # [rad]
            "simulator.sensor_noise.v": {"uniform": [0.0, 0.05]},  # [rad/s]
            "simulator.sensor_noise.base_orientation": {"uniform": [0.0, 0.005]},  # [rad]
            "simulator.sensor_noise.base_angular_velocity": {"uniform": [0.0, 0.05]},
            "simulator.sensor_noise.base_velocity": {"uniform": [0.0, 0.02]},  # [m/s]
        }, []
    if kind == "ground":
        return {
            "simulator.ground.timeconst": {"choice": [0.005, 0.02, 0.04]},  # [s] stiff..soft
            "simulator.ground.friction": {"uniform": [0.5, 1.2]},
        }, []
    if kind == "push":
        return {}, []
    raise ValueError(f"unknown error type {kind!r}: one of {ERROR_TYPES}")


def matched_edits(scenario: str) -> list[str]:
    """``--set`` edits that drop every ``id_gains`` of ``scenario`` (the ID laws then match
    MPTC's impedance at the first state). A walking stack's generated tasks are replaced by
    copies without ``id_gains`` (a file's task of the same name replaces the generated one)."""
    import yaml

    from mptc.safe_yaml import parse_yaml, read_text
    from mptc.scenarios import loader
    from mptc.walking.stack import walking_tasks

    path = loader.scenario_path(scenario)
    raw = parse_yaml(read_text(path), str(path))
    assert isinstance(raw, dict)  # a built-in scenario file
    own = raw.get("tasks") or []
    stack = (raw.get("walking") or {}).get("stack")
    if stack:
        gen = [{k: v for k, v in t.items() if k != "id_gains"}
               for t in walking_tasks(stack["torso"]) if "id_gains" in t]  # fmt: skip
        return ["tasks=" + yaml.safe_dump(gen, default_flow_style=True, width=10**6).strip()]
    return [f"tasks.{i}.id_gains=null" for i, t in enumerate(own) if t.get("id_gains")]


def campaign(task_name: str, arm: str) -> dict[str, Any]:
    """The campaign mapping of one task and arm (module docstring)."""
    task = TASKS[task_name]
    kinds = ERROR_TYPES if arm.startswith("all") else (arm,)
    perturbations: dict[str, Any] = {}
    fixed: list[str] = []
    for kind in kinds:
        p, s = errors_of(kind, task.robot)
        perturbations.update(p)
        fixed += s
    variants: list[dict[str, Any]] = [{"name": "mptc", "controller": "mptc"},
                                      {"name": "id", "controller": "id"}]  # fmt: skip
    if task.walk:
        variants.append({"name": "hybrid", "controller": None})
    what = "every error type at once" if arm.startswith("all") else f"{arm} errors alone"
    out: dict[str, Any] = {
        "name": f"model-errors-{task_name}-{arm}",
        "description": f"{task_name}: {what}; MPTC against ID at matched impedance"
        + (" and the hybrid (MPTC feet, ID for the rest)" if task.walk else "")
        + " (issue 18 items 5-6; src/mptc/campaigns/model_errors.py).",
        "scenario": task.scenario,
    }
    if task.duration is not None:
        out["duration"] = task.duration
    out["set"] = [*task.set, *matched_edits(task.scenario), *fixed]
    out["trials"] = TRIALS_ALL if arm.startswith("all") else TRIALS_ALONE
    out["seed"] = 3000 + 100 * list(TASKS).index(task_name) + ARMS.index(arm)
    out["variants"] = variants
    if perturbations:
        out["perturbations"] = perturbations
    out["primary"] = [v["name"] for v in variants[1:]]
    if "push" in kinds:
        out["push"] = {"frame": task.robot.push_frame,
                       "start": {"uniform": list(task.push_start)}, "duration": 0.1,
                       "force": {"uniform": list(task.push_force)}}  # fmt: skip
    return out


def file_name(task_name: str, arm: str) -> str:
    return f"model-errors-{task_name}-{arm}.yaml"


def render(task_name: str, arm: str) -> str:
    """The text of one campaign file: a header comment and the mapping."""
    import yaml

    c = campaign(task_name, arm)
    secs = SECONDS_PER_TRIAL.get(task_name)
    n = c["trials"] * len(c["variants"])
    timing = (f"# Measured: ~{secs:g} s per full-length trial on 1 worker (smoke run, shared "
              f"machine); {n} trials here: ~{n * secs / 2 / 3600:.1f} h on 2 workers.\n"
              if secs else "")  # fmt: skip
    head = (
        "# GENERATED by `python -m mptc.campaigns.model_errors`: edit that module, not this "
        "file.\n"
        f"# {c['description']}\n"
        "# trials: per variant (a parameter: TRIALS_ALONE / TRIALS_ALL of the module).\n"
        f"{timing}"
    )
    return head + yaml.safe_dump(c, sort_keys=False, default_flow_style=None, width=100)


def all_files() -> dict[str, str]:
    """File name -> text of every campaign of the set."""
    return {file_name(t, a): render(t, a) for t in TASKS for a in ARMS}


def trial_count(arms: tuple[str, ...] = ARMS) -> int:
    """Trials of every variant of every task's ``arms``."""
    return sum(c["trials"] * len(c["variants"])
               for c in (campaign(t, a) for t in TASKS for a in arms))  # fmt: skip


def estimated_hours(arms: tuple[str, ...] = ARMS, workers: int = 2) -> float:
    """Wall time of ``arms`` of every task at :data:`SECONDS_PER_TRIAL` on ``workers``
    (perfect scaling; failed trials stop at the fall, so this is an upper estimate)."""
    secs = sum(c["trials"] * len(c["variants"]) * SECONDS_PER_TRIAL[t]
               for t in TASKS for c in (campaign(t, a) for a in arms))  # fmt: skip
    return secs / workers / 3600


def main(argv: list[str] | None = None) -> int:
    """Write every file of the set into this package's folder (or the folder given)."""
    args = sys.argv[1:] if argv is None else argv
    folder = Path(args[0]) if args else Path(__file__).parent
    for name, text in all_files().items():
        (folder / name).write_text(text, encoding="utf-8")
    print(f"{len(all_files())} campaign files written to {folder}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
