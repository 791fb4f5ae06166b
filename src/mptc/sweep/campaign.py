"""A campaign file: a base scenario, controller variants, perturbation distributions, trials.

    name: robustness-stand
    scenario: talos-stand            # built-in name or path (relative to the campaign file)
    duration: 4.0                    # optional: overrides the scenario's [s]
    set: ["walking.steps=6"]         # optional: --set edits of the base scenario, every variant
    trials: 50                       # per variant
    seed: 1
    hf_cutoff_hz: 20.0               # cut-off of the high-frequency torque power [Hz]
    variants:                        # default: mptc and id
      - {name: mptc, controller: mptc}
      - {name: id, controller: id}
      - {name: mptc-soft-feet, controller: mptc, set: ["tasks.5.K=1000"]}
      - {name: fd-ptc, controller: mptc, set: ["granularity=fully_decoupled"]}
    perturbations:                   # scenario key -> distribution
      simulator.plant.mass_scale: {uniform: [0.95, 1.2]}
      simulator.ground.timeconst: {choice: [0.005, 0.02, 0.04]}
      simulator.plant.coulomb_friction: {normal: [1.0, 0.5], min: 0.0}
      simulator.plant.viscous_friction: {grid: [0.0, 0.5, 1.0]}
      simulator.plant.links.torso_2_link.com_offset:   # a 3-vector: length and direction
        {magnitude: {uniform: [0.0, 0.02]}, direction: sphere}
    primary: [id, {variant: id, metric: torque_hf_ms_Nm2}]  # optional: the hypotheses, one
                                     # Holm family: a variant's survival against the first's,
                                     # or a metric on the trials both survived; rest exploratory
    push:                            # optional: one random horizontal push per trial
      frame: base_link
      start: {uniform: [1.0, 2.0]}   # [s]
      duration: 0.1                  # [s]
      force: {uniform: [50, 250]}    # magnitude [N], direction uniform in the plane

Trial ``i`` of every variant gets the same perturbation values (a paired comparison). Every
random stream of a trial has its own generator, ``numpy.random.SeedSequence(seed,
spawn_key=(i, key_hash(name)))``: one per perturbation key, one for the push (``"push"``) and
one seed per random section of the scenario (``simulator.sensor_noise.seed``,
``random_pushes.seed``), so every trial can be rerun on its own from its id, two trials get
different noise, and adding a key does not change the draws of the others. ``grid``
distributions cycle through their levels with i. A vector key (:class:`VectorDistribution`:
a per-link CoM offset) draws its length and then its direction from its key's one stream;
its row columns are ``<key>.x``, ``<key>.y``, ``<key>.z`` and ``<key>.norm``.
"""

from __future__ import annotations

import copy
import hashlib
import math
import os
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np

from mptc.errors import ScenarioError
from mptc.extras import needs
from mptc.safe_yaml import parse_yaml, read_text
from mptc.scenarios import loader
from mptc.sweep.stats import PAIRED_METRICS, is_paired_metric

with needs("sweep"):
    import yaml
    from pydantic import (
        BaseModel,
        ConfigDict,
        Discriminator,
        Field,
        Tag,
        ValidationError,
        model_validator,
    )

Finite = Annotated[float, Field(allow_inf_nan=False)]
#: the values that stand for "no bound" when a normal without min/max is checked against its key
UNBOUNDED_LOW, UNBOUNDED_HIGH = -1e300, 1e300
#: the scenario keys whose seed each trial draws from its own stream (when the section is set)
RANDOM_SEED_KEYS = ("simulator.sensor_noise.seed", "random_pushes.seed")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Distribution(_Strict):
    """Exactly one of uniform [low, high], normal [mean, std], choice [values], grid [levels];
    ``min``/``max`` clip a normal draw."""

    uniform: tuple[Finite, Finite] | None = None
    normal: tuple[Finite, Finite] | None = None
    choice: list[Finite] | None = None
    grid: list[Finite] | None = None
    min: Finite | None = None
    max: Finite | None = None

    @model_validator(mode="after")
    def _one_kind(self) -> Distribution:
        kinds = [k for k in ("uniform", "normal", "choice", "grid") if getattr(self, k) is not None]
        if len(kinds) != 1:
            raise ValueError(
                "give exactly one of uniform: [low, high], normal: [mean, std], choice: [...], "
                f"grid: [...]; got {kinds or 'none'}"
            )
        if self.uniform is not None and not self.uniform[0] < self.uniform[1]:
            raise ValueError(f"uniform needs low < high, got {list(self.uniform)}")
        if self.normal is not None and not self.normal[1] > 0:
            raise ValueError(f"normal needs std > 0, got {self.normal[1]}")
        if (self.min is not None or self.max is not None) and self.normal is None:
            raise ValueError("min/max clip a normal only; give the range in uniform/choice/grid")
        if self.min is not None and self.max is not None and not self.min < self.max:
            raise ValueError(f"min must be below max, got min {self.min}, max {self.max}")
        for k in ("choice", "grid"):
            values = getattr(self, k)
            if values is not None and not values:
                raise ValueError(f"{k} needs at least one value")
        return self

    def support(self) -> list[float]:
        """The extreme values a draw can take: both ends of a uniform, the clip bounds of a
        normal (+-1e300 for a side without ``min``/``max``: a normal's support is unbounded),
        every value of a choice or grid."""
        if self.levels is not None:
            return list(self.levels)
        if self.uniform is not None:
            return list(self.uniform)
        return [UNBOUNDED_LOW if self.min is None else self.min,
                UNBOUNDED_HIGH if self.max is None else self.max]  # fmt: skip

    @property
    def levels(self) -> list[float] | None:
        """The discrete values (choice, grid), None for continuous distributions."""
        return self.choice if self.choice is not None else self.grid

    def draw(self, rng: np.random.Generator, index: int) -> float:
        if self.grid is not None:
            return float(self.grid[index % len(self.grid)])
        if self.choice is not None:
            return float(self.choice[int(rng.integers(len(self.choice)))])
        if self.uniform is not None:
            return float(rng.uniform(*self.uniform))
        assert self.normal is not None
        x = float(rng.normal(*self.normal))
        return float(np.clip(x, -math.inf if self.min is None else self.min,
                             math.inf if self.max is None else self.max))  # fmt: skip


#: the row columns of a vector perturbation: ``<key>.<suffix>`` (components, then the length)
VECTOR_COLUMNS = ("x", "y", "z", "norm")


class VectorDistribution(_Strict):
    """A 3-vector key (a link's ``com_offset`` [m]): its length drawn from ``magnitude`` (any
    distribution above, of values >= 0), its direction uniform on the unit sphere
    (``direction: sphere``, the only one), both from the key's one stream."""

    magnitude: Distribution
    direction: Literal["sphere"] = "sphere"

    @model_validator(mode="after")
    def _non_negative(self) -> VectorDistribution:
        low = min(self.magnitude.support())
        if low < 0:
            raise ValueError(
                f"magnitude is a vector's length and can be drawn {low:g}; give values >= 0 "
                "(a normal needs min: 0)"
            )
        return self

    def draw(self, rng: np.random.Generator, index: int) -> dict[str, float]:
        """The components and the length, keyed by :data:`VECTOR_COLUMNS`."""
        length = self.magnitude.draw(rng, index)
        u = rng.standard_normal(3)
        x, y, z = (float(c) for c in length * u / np.linalg.norm(u))
        return {"x": x, "y": y, "z": z, "norm": length}


#: a perturbation: a number's distribution, or a 3-vector's (a mapping with ``magnitude``)
Perturbation = Annotated[
    Annotated[Distribution, Tag("scalar")] | Annotated[VectorDistribution, Tag("vector")],
    Discriminator(
        lambda v: (
            "vector"
            if isinstance(v, VectorDistribution) or (isinstance(v, dict) and "magnitude" in v)
            else "scalar"
        )
    ),
]


class Variant(_Strict):
    """A controller to compare: ``controller`` (mptc | id | pdplus) and ``--set`` edits."""

    name: str = Field(pattern=r"^[A-Za-z0-9_.+-]+$")
    controller: Literal["mptc", "id", "pdplus"] | None = None
    set: list[str] = []


class PrimaryMetric(_Strict):
    """A primary comparison of a metric: ``variant`` against the first variant on ``metric``
    (a row column: ``torque_hf_ms_Nm2``, ``m:max_dcm_error_m``, ``rms:<task>`` ...), on the
    trials both survived."""

    variant: str
    metric: str

    @model_validator(mode="after")
    def _known(self) -> PrimaryMetric:
        if not is_paired_metric(self.metric):
            raise ValueError(
                f"primary metric {self.metric!r} is not one the report compares: one of "
                f"{list(PAIRED_METRICS)}, rms:<task> or max:<task>"
            )
        return self


class PushSpec(_Strict):
    """One horizontal push per trial at ``frame``: start [s], duration [s], force [N]."""

    frame: str
    start: Distribution
    duration: Finite = Field(gt=0)
    force: Distribution


#: an entry of ``primary``: a variant's name, or a mapping (errors then name its keys)
PrimaryEntry = Annotated[
    Annotated[str, Tag("variant")] | Annotated[PrimaryMetric, Tag("metric")],
    Discriminator(lambda v: "variant" if isinstance(v, str) else "metric"),
]


def primary_key(p: str | PrimaryMetric) -> tuple[str, str]:
    """(variant, what is compared): "survived" for a variant's name, else the metric."""
    return (p, "survived") if isinstance(p, str) else (p.variant, p.metric)


class Campaign(_Strict):
    name: str
    description: str = ""
    scenario: str
    duration: Finite | None = Field(default=None, gt=0)
    set: list[str] = Field(default=[], description="--set edits of the base, every variant")
    trials: int = Field(ge=1, le=100_000)
    seed: int = Field(ge=0)
    hf_cutoff_hz: Finite = Field(default=20.0, gt=0)
    variants: list[Variant] = Field(
        default_factory=lambda: [
            Variant(name="mptc", controller="mptc"),
            Variant(name="id", controller="id"),
        ]  # fmt: skip
    )
    perturbations: dict[str, Perturbation] = {}
    push: PushSpec | None = None
    primary: list[PrimaryEntry] = Field(
        default=[],
        description="the primary hypotheses (named before the campaign runs; one family, "
        "Holm-corrected): a variant's name (its survival against the first variant's) or "
        "{variant, metric} (a metric on the trials both survived); the rest are exploratory",
    )

    @model_validator(mode="after")
    def _primary(self) -> Campaign:
        names = [v.name for v in self.variants]
        keys = []
        for p in self.primary:
            name = p if isinstance(p, str) else p.variant
            if name not in names[1:]:
                raise ValueError(
                    f"primary names variants compared with the first ({names[0] if names else '-'}"
                    f"): one of {names[1:]}, got {name!r}"
                )
            keys.append(primary_key(p))
        if len(set(keys)) != len(keys):
            raise ValueError(f"primary lists a comparison twice: {keys}")
        return self

    @model_validator(mode="after")
    def _keys(self) -> Campaign:
        for key in self.perturbations:
            if not key or any(not p for p in key.split(".")) or "=" in key:
                raise ValueError(f"a perturbation key is a dotted scenario key, got {key!r}")
        for key in self.vector_keys():
            twice = [f"{key}.{c}" for c in VECTOR_COLUMNS if f"{key}.{c}" in self.perturbations]
            if twice:
                raise ValueError(f"{twice[0]!r} is a column of the vector key {key!r}: drop one")
        return self

    def vector_keys(self) -> list[str]:
        """The perturbation keys of 3-vectors (:class:`VectorDistribution`), sorted."""
        return sorted(k for k, d in self.perturbations.items()
                      if isinstance(d, VectorDistribution))  # fmt: skip

    def vector_columns(self) -> frozenset[str]:
        """The row keys (without ``p:``) of every vector key's components and length."""
        return frozenset(f"{k}.{c}" for k in self.vector_keys() for c in VECTOR_COLUMNS)

    @model_validator(mode="after")
    def _unique_variants(self) -> Campaign:
        names = [v.name for v in self.variants]
        if len(set(names)) != len(names) or not names:
            raise ValueError(f"variant names must be unique and at least one, got {names}")
        return self


def key_hash(name: str) -> int:
    """A stable 63-bit integer of a stream's name (Python's ``hash`` changes per process)."""
    return int.from_bytes(hashlib.sha256(name.encode()).digest()[:8], "little") >> 1


def stream(seed: int, index: int, name: str) -> np.random.Generator:
    """The generator of stream ``name`` of trial ``index`` (module docstring)."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index, key_hash(name))))


class LoadedCampaign:
    """A validated campaign: its spec, its file (errors name it), the base scenario's content
    (a mapping, robot paths made absolute, so a worker needs no file of the client), the
    base scenario's file and events, and per variant the random sections it has."""

    def __init__(
        self,
        spec: Campaign,
        file: str,
        scenario: dict[str, Any],
        scenario_file: str = "",
        events: list[dict] | None = None,
        seed_keys: dict[str, list[str]] | None = None,
    ) -> None:
        self.spec, self.file, self.scenario, self.scenario_file = (
            spec,
            file,
            scenario,
            scenario_file,
        )
        self.base_events = events or []
        self.seed_keys = seed_keys or {}

    @property
    def name(self) -> str:
        return self.spec.name

    def payload(self) -> dict[str, Any]:
        """Everything a worker needs to run any trial (plain data, no paths of the client)."""
        return {"campaign": self.spec.model_dump(mode="json"), "file": self.file,
                "scenario": self.scenario, "scenario_file": self.scenario_file,
                "events": self.base_events, "seed_keys": self.seed_keys}  # fmt: skip

    @classmethod
    def from_payload(cls, p: dict[str, Any]) -> LoadedCampaign:
        """The campaign of :meth:`payload` (checked by the client already)."""
        return cls(Campaign.model_validate(p["campaign"]), p["file"], p["scenario"],
                   p["scenario_file"], p["events"], p["seed_keys"])  # fmt: skip

    def trial_ids(self) -> list[str]:
        return [f"{v.name}-{i:05d}" for v in self.spec.variants for i in range(self.spec.trials)]

    def parse_id(self, trial_id: str) -> tuple[Variant, int]:
        name, _, idx = trial_id.rpartition("-")
        for v in self.spec.variants:
            if v.name == name and idx.isdigit() and int(idx) < self.spec.trials:
                return v, int(idx)
        raise ScenarioError(
            f"no trial {trial_id!r} in campaign {self.name!r}: ids are <variant>-<index>, "
            f"variants {[v.name for v in self.spec.variants]}, index < {self.spec.trials}",
            self.file,
            "trials",
        )

    def sample(self, index: int) -> dict[str, float]:
        """The perturbation values of trial ``index`` (the same for every variant), each key
        from its own stream."""
        seed = self.spec.seed
        out: dict[str, float] = {}
        for key, d in sorted(self.spec.perturbations.items()):
            x = d.draw(stream(seed, index, key), index)
            if isinstance(x, dict):  # a vector: its components and length
                out.update({f"{key}.{c}": v for c, v in x.items()})
            else:
                out[key] = x
        p = self.spec.push
        if p is not None:
            rng = stream(seed, index, "push")
            out["push.start_s"] = p.start.draw(rng, index)
            out["push.force_N"] = p.force.draw(rng, index)
            out["push.angle_rad"] = float(rng.uniform(0.0, 2.0 * math.pi))
        return out

    def seeds(self, variant: Variant, index: int) -> dict[str, int]:
        """The seeds of the random sections ``variant``'s scenario has (sensor noise, random
        pushes): drawn per trial, the same for every variant of trial ``index`` (a seed the
        campaign perturbs itself is left to its distribution)."""
        keys = [k for k in self.seed_keys.get(variant.name, []) if k not in self.spec.perturbations]
        return {k: int(stream(self.spec.seed, index, k).integers(2**31)) for k in keys}

    def overrides(self, variant: Variant, values: dict[str, float]) -> list[str]:
        """The ``--set`` edits of one trial: the campaign's, the variant's, the duration, the
        perturbations (later edits of the same key win)."""
        out = [*self.spec.set, *variant.set]
        if self.spec.duration is not None:
            out.append(f"duration={self.spec.duration!r}")
        vector = self.spec.vector_columns()
        out += [f"{k}={v!r}" for k, v in values.items()
                if not k.startswith("push.") and k not in vector]  # fmt: skip
        out += [f"{k}={[values[f'{k}.{c}'] for c in VECTOR_COLUMNS[:3]]!r}"
                for k in self.spec.vector_keys()]  # fmt: skip
        p = self.spec.push
        if p is not None:
            f, a = values["push.force_N"], values["push.angle_rad"]
            start = values["push.start_s"]
            push = {"type": "external_wrench", "name": "sweep_push", "start": start,
                    "end": start + p.duration, "frame": p.frame,
                    "wrench": [f * math.cos(a), f * math.sin(a), 0.0, 0.0, 0.0, 0.0]}  # fmt: skip
            events = [*self.base_events, push]
            out.append("events=" + yaml.safe_dump(events, default_flow_style=True).strip())
        return out

    def trial_overrides(self, variant: Variant, index: int) -> list[str]:
        """Every edit of trial ``index`` of ``variant``: :meth:`overrides` and the seeds."""
        edits = self.overrides(variant, self.sample(index))
        return edits + [f"{k}={v}" for k, v in self.seeds(variant, index).items()]


def builtin_campaigns() -> dict[str, str]:
    """Name -> description of the campaigns shipped in ``mptc/campaigns``."""
    from importlib import resources

    out = {}
    for f in sorted(resources.files("mptc.campaigns").iterdir(), key=lambda x: x.name):
        if f.name.endswith(".yaml"):
            raw = parse_yaml(f.read_text(encoding="utf-8"), f.name)
            desc = raw.get("description", "") if isinstance(raw, dict) else ""
            out[f.name[:-5]] = " ".join(str(desc).split())
    return out


def campaign_path(name_or_path: str) -> Path:
    """A built-in campaign name (``mptc/campaigns/NAME.yaml``) or a file path; ScenarioError
    listing the built-in names for anything else (also for what is no text or path)."""
    from importlib import resources

    folder = resources.files("mptc.campaigns")
    names = sorted(x.name[:-5] for x in folder.iterdir() if x.name.endswith(".yaml"))
    if not isinstance(name_or_path, (str, os.PathLike)) or not isinstance(
        os.fspath(name_or_path), str
    ):
        raise ScenarioError(
            f"a campaign is a built-in name ({', '.join(names)}) or the path of a campaign "
            f"file, as str or pathlib.Path; got {type(name_or_path).__name__} "
            f"{str(name_or_path)[:80]!r}"
        )
    builtin = folder.joinpath(f"{name_or_path}.yaml")
    if builtin.is_file():
        return Path(str(builtin))
    p = Path(name_or_path)
    if p.is_file():
        return p
    raise ScenarioError(
        f"no campaign {name_or_path!r}: give a built-in name ({', '.join(names)}) or a file path"
    )


def load_campaign(name_or_path: str) -> LoadedCampaign:
    """Validate a campaign file and check, before any trial runs, that every variant's
    scenario of trial 0, every perturbation at each end of its distribution's support, the
    duration and the push resolve to valid scenarios of the base (ScenarioError naming the
    campaign file and key otherwise)."""
    path = campaign_path(name_or_path)
    file = str(path.resolve())
    raw = parse_yaml(read_text(path), file)  # duplicate keys and alias bombs refused
    if not isinstance(raw, dict):
        raise ScenarioError("a campaign file is a mapping of keys (see docs/sweep.md)", file)
    try:
        spec = Campaign.model_validate(raw)
    except ValidationError as exc:
        # an unknown key explains the other errors it causes (a misspelt required key): first
        err = sorted(exc.errors(), key=lambda e: e["type"] != "extra_forbidden")[0]
        key = ".".join(str(p) for p in err["loc"]) or "(top level)"
        msg = str(err["msg"]).removeprefix("Value error, ")
        if err["type"] == "extra_forbidden":
            msg = "unknown key; see docs/sweep.md for the keys of a campaign"
        raise ScenarioError(f"{msg} (got {str(err.get('input'))[:200]!r})", file, key) from None
    rel = path.parent / spec.scenario
    scenario_file = str(rel) if rel.is_file() else spec.scenario
    try:
        sfile = str(loader.scenario_path(scenario_file).resolve())
        base_raw = parse_yaml(read_text(Path(sfile)), sfile)
        base, _ = loader.load(sfile)
    except ScenarioError as exc:
        raise ScenarioError(f"base scenario: {exc}", file, "scenario") from None
    assert isinstance(base_raw, dict)  # loader.load refuses anything else
    events = [e.model_dump(mode="json") for e in base.events]
    lc = LoadedCampaign(spec, file, absolute_paths(base_raw, sfile), sfile, events)
    from mptc.sweep.checks import check_campaign

    check_campaign(lc, base)
    return lc


def absolute_paths(raw: dict[str, Any], sfile: str) -> dict[str, Any]:
    """The scenario mapping with its robot file paths absolute (a mapping's relative paths
    would be read from the worker's working folder)."""
    from mptc import robots

    out = copy.deepcopy(raw)
    folder = Path(sfile).parent
    robot = out.get("robot")
    if isinstance(robot, str) and robot.startswith(robots.ERD_PREFIX):
        pass  # example-robot-data's own folder, wherever it is installed
    elif isinstance(robot, str) and robot not in robots.names():
        near = robots.resolve_path(robot, folder)
        if near.is_file():
            out["robot"] = str(near.resolve())
    elif isinstance(robot, dict):
        for k in ("file", "srdf"):
            v = robot.get(k)
            if isinstance(v, str) and v.startswith(robots.ERD_PREFIX):
                continue
            if isinstance(v, str) and (near := robots.resolve_path(v, folder)).is_file():
                robot[k] = str(near.resolve())
    return out


def robot_files(scenario: dict[str, Any]) -> list[Path]:
    """The robot files (URDF/MJCF, SRDF) a resolved scenario mapping reads (none for a
    built-in robot name)."""
    from mptc import robots

    robot = scenario.get("robot")
    paths = [robot] if isinstance(robot, str) else []
    if isinstance(robot, dict):
        paths = [robot[k] for k in ("file", "srdf") if isinstance(robot.get(k), str)]
    found = [robots.resolve_path(p) for p in paths if isinstance(p, str)]
    return [p for p in found if p.is_absolute() and p.is_file()]
