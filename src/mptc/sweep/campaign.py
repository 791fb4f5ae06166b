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
    push:                            # optional: one random horizontal push per trial
      frame: base_link
      start: {uniform: [1.0, 2.0]}   # [s]
      duration: 0.1                  # [s]
      force: {uniform: [50, 250]}    # magnitude [N], direction uniform in the plane

Trial ``i`` of every variant gets the same perturbation values (a paired comparison): they
are drawn from ``numpy.random.SeedSequence(seed, spawn_key=(i,))``, so every trial can be
rerun on its own from its id. ``grid`` distributions cycle through their levels with i.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np

from mptc.errors import ScenarioError
from mptc.extras import needs
from mptc.scenarios import loader

with needs("sweep"):
    import yaml
    from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

Finite = Annotated[float, Field(allow_inf_nan=False)]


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
        for k in ("choice", "grid"):
            values = getattr(self, k)
            if values is not None and not values:
                raise ValueError(f"{k} needs at least one value")
        return self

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


class Variant(_Strict):
    """A controller to compare: ``controller`` (mptc | id | pdplus) and ``--set`` edits."""

    name: str = Field(pattern=r"^[A-Za-z0-9_.+-]+$")
    controller: Literal["mptc", "id", "pdplus"] | None = None
    set: list[str] = []


class PushSpec(_Strict):
    """One horizontal push per trial at ``frame``: start [s], duration [s], force [N]."""

    frame: str
    start: Distribution
    duration: Finite = Field(gt=0)
    force: Distribution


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
    perturbations: dict[str, Distribution] = {}
    push: PushSpec | None = None

    @model_validator(mode="after")
    def _unique_variants(self) -> Campaign:
        names = [v.name for v in self.variants]
        if len(set(names)) != len(names) or not names:
            raise ValueError(f"variant names must be unique and at least one, got {names}")
        return self


class LoadedCampaign:
    """A validated campaign with its file, the base scenario's path and the base events."""

    def __init__(self, spec: Campaign, file: str, scenario_file: str, events: list[dict]):
        self.spec, self.file, self.scenario_file, self.base_events = (
            spec,
            file,
            scenario_file,
            events,
        )

    @property
    def name(self) -> str:
        return self.spec.name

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
        """The perturbation values of trial ``index`` (the same for every variant)."""
        rng = np.random.default_rng(np.random.SeedSequence(self.spec.seed, spawn_key=(index,)))
        out = {key: d.draw(rng, index) for key, d in sorted(self.spec.perturbations.items())}
        p = self.spec.push
        if p is not None:
            out["push.start_s"] = p.start.draw(rng, index)
            out["push.force_N"] = p.force.draw(rng, index)
            out["push.angle_rad"] = float(rng.uniform(0.0, 2.0 * math.pi))
        return out

    def overrides(self, variant: Variant, values: dict[str, float]) -> list[str]:
        """The ``--set`` edits of one trial: the campaign's, the variant's, the duration, the
        perturbations (later edits of the same key win)."""
        out = [*self.spec.set, *variant.set]
        if self.spec.duration is not None:
            out.append(f"duration={self.spec.duration!r}")
        out += [f"{k}={v!r}" for k, v in values.items() if not k.startswith("push.")]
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


def builtin_campaigns() -> dict[str, str]:
    """Name -> description of the campaigns shipped in ``mptc/campaigns``."""
    from importlib import resources

    out = {}
    for f in sorted(resources.files("mptc.campaigns").iterdir(), key=lambda x: x.name):
        if f.name.endswith(".yaml"):
            raw = yaml.safe_load(f.read_text(encoding="utf-8")) or {}
            out[f.name[:-5]] = " ".join(str(raw.get("description", "")).split())
    return out


def campaign_path(name_or_path: str) -> Path:
    """A built-in campaign name (``mptc/campaigns/NAME.yaml``) or a file path."""
    from importlib import resources

    folder = resources.files("mptc.campaigns")
    builtin = folder.joinpath(f"{name_or_path}.yaml")
    if builtin.is_file():
        return Path(str(builtin))
    p = Path(name_or_path)
    if p.is_file():
        return p
    names = sorted(x.name[:-5] for x in folder.iterdir() if x.name.endswith(".yaml"))
    raise ScenarioError(
        f"no campaign {name_or_path!r}: give a built-in name ({', '.join(names)}) or a file path"
    )


def load_campaign(name_or_path: str) -> LoadedCampaign:
    """Validate a campaign file and check, before any trial runs, that every perturbation key,
    variant edit and the push frame apply to the base scenario (ScenarioError with file and
    key otherwise)."""
    path = campaign_path(name_or_path)
    file = str(path)
    try:
        raw = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"not a readable YAML campaign: {exc}", file) from None
    if not isinstance(raw, dict):
        raise ScenarioError("a campaign file is a mapping of keys (see mptc.sweep)", file)
    try:
        spec = Campaign.model_validate(raw)
    except ValidationError as exc:
        err = exc.errors()[0]
        key = ".".join(str(p) for p in err["loc"])
        raise ScenarioError(
            f"{err['msg']} (got {str(err.get('input'))[:200]!r})", file, key
        ) from None
    scen = spec.scenario
    rel = path.parent / scen
    scenario_file = str(rel) if rel.is_file() else scen
    try:
        base, sfile = loader.load(scenario_file)
    except ScenarioError as exc:
        raise ScenarioError(f"base scenario: {exc}", file, "scenario") from None
    events = [e.model_dump(mode="json") for e in base.events]
    lc = LoadedCampaign(spec, file, sfile, events)
    # every edit must apply: try trial 0 of every variant against the scenario schema
    for key in spec.perturbations:
        _check_key(lc, [f"{key}={spec.perturbations[key].draw(np.random.default_rng(0), 0)!r}"],
                   file, f"perturbations.{key}")  # fmt: skip
    _check_key(lc, spec.set, file, "set")
    for i, v in enumerate(spec.variants):
        _check_key(lc, [*spec.set, *v.set], file, f"variants[{i}].set")
    plant_keys = [k for k in spec.perturbations if k.startswith("simulator.plant.")]
    if plant_keys:
        _check_plant_names(lc, base.robot, file, plant_keys)
    if spec.push is not None:
        _check_key(lc, lc.overrides(Variant(name="check"), lc.sample(0)), file, "push")
        model_frames = _frames(base.robot)
        if spec.push.frame not in model_frames:
            raise ScenarioError(
                f"unknown frame {spec.push.frame!r} of robot {base.robot!r}", file, "push.frame"
            )
    return lc


def _check_key(lc: LoadedCampaign, edits: list[str], file: str, key: str) -> None:
    try:
        loader.load(lc.scenario_file, edits)
    except ScenarioError as exc:
        raise ScenarioError(f"does not apply to the scenario: {exc}", file, key) from None


def _check_plant_names(lc: LoadedCampaign, robot: Any, file: str, keys: list[str]) -> None:
    """The joints and links the plant perturbations name exist in the robot (the schema
    cannot know them): ScenarioError at the first such perturbation otherwise."""
    from mptc.robots import load as load_robot
    from mptc.scenarios.build_simulator import plant_errors

    edits = lc.overrides(Variant(name="check"), lc.sample(0))
    scenario, sfile = loader.load(lc.scenario_file, edits)
    try:
        plant_errors(scenario.simulator.plant, load_robot(robot), sfile)
    except ScenarioError as exc:
        key = next((k for k in keys if exc.key is not None and k.startswith(exc.key)), keys[0])
        raise ScenarioError(f"does not apply to the scenario: {exc}", file,
                            f"perturbations.{key}") from None  # fmt: skip


def _frames(robot: Any) -> set[str]:
    from mptc.robots import load as load_robot

    model = load_robot(robot)
    return {f.name for f in model.model.frames}
