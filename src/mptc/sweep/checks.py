"""Everything about a campaign that can be checked before its first trial, checked then.

A campaign used to be checked when a trial ran: a distribution that could draw a negative
mass scale stopped the campaign at that trial, and every rerun stopped there again. Now, in
this order, each failure a :class:`~mptc.errors.ScenarioError` naming the campaign file and
its key (the scenario's own message inside):

1. ``set`` and ``duration`` against the base scenario;
2. every perturbation at each end of its distribution's support
   (:meth:`~mptc.sweep.campaign.Distribution.support`: a normal without ``min`` can draw any
   value below its mean, so it is refused for a key that must be positive); a vector key with
   a vector of each extreme length;
3. the push: its frame, its start inside the run, a force magnitude >= 0; the joints and
   links the plant perturbations name (the schema cannot know them);
4. every variant's scenario of trial 0 resolved, validated and *built* (robot, tasks, gains,
   plant errors, simulator), which is what a trial does before it simulates;
5. the number of random pushes a trial would build (at most :data:`MAX_RANDOM_PUSHES`);
6. the task of a primary ``rms:<task>`` / ``max:<task>`` metric, in the variants it compares.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from mptc.errors import MptcError, ScenarioError
from mptc.scenarios import loader
from mptc.scenarios import schema as S
from mptc.sweep.campaign import VectorDistribution

if TYPE_CHECKING:
    from mptc.scenarios.spec import RunSpec
    from mptc.sweep.campaign import LoadedCampaign

#: the most random pushes (``random_pushes``: rate x its interval) one trial may build
MAX_RANDOM_PUSHES = 10_000


def _load(lc: LoadedCampaign, edits: list[str], key: str, why: str = "") -> S.Scenario:
    """The base scenario with ``edits``; a ScenarioError at the campaign's ``key`` if not."""
    try:
        return loader.load(lc.scenario, edits)[0]
    except ScenarioError as exc:
        inner = str(exc).removeprefix(f"{loader.DICT_SOURCE}: ")
        raise ScenarioError(f"{why}the base scenario refuses it: {inner}", lc.file, key) from None


def check_campaign(lc: LoadedCampaign, base: S.Scenario) -> None:
    """Run every check of the module docstring; sets ``lc.seed_keys`` on the way."""
    spec = lc.spec
    _load(lc, list(spec.set), "set")
    common = list(spec.set)
    if spec.duration is not None:
        common.append(f"duration={spec.duration!r}")
        _load(lc, common, "duration")
    for key, dist in sorted(spec.perturbations.items()):
        vector = isinstance(dist, VectorDistribution)
        scalar = dist.magnitude if isinstance(dist, VectorDistribution) else dist
        kind = next(k for k in ("uniform", "normal", "choice", "grid") if getattr(scalar, k))
        for x in scalar.support():
            unbounded = abs(x) >= 1e300
            side = "min" if x < 0 else "max"
            why = (f"a normal without {side} can draw any value (checked with {x:g}); "
                   f"give {side} inside the key's range: " if unbounded
                   else f"{kind} can draw {x:g}: ")  # fmt: skip
            value = [x, 0.0, 0.0] if vector else x  # a vector's length along x
            _load(lc, [*common, f"{key}={value!r}"], f"perturbations.{key}", why)
    if spec.push is not None:
        _check_push(lc, base, common)
    plant_keys = [k for k in spec.perturbations if k.startswith("simulator.plant.")]
    if plant_keys:
        _check_plant_names(lc, plant_keys)
    seed_keys: dict[str, list[str]] = {}
    for i, v in enumerate(spec.variants):
        edits = lc.overrides(v, lc.sample(0))
        scenario = _load(lc, edits, f"variants[{i}]", f"variant {v.name!r}, trial 0: ")
        seed_keys[v.name] = _random_sections(scenario)
        _check_pushes(lc, scenario, f"variants[{i}]")
        try:
            built = loader.build(scenario, loader.DICT_SOURCE, v.controller)
        except MptcError as exc:
            inner = str(exc).removeprefix(f"{loader.DICT_SOURCE}: ")
            raise ScenarioError(
                f"variant {v.name!r}, trial 0 cannot be built: {inner}", lc.file, f"variants[{i}]"
            ) from None
        if spec.push is not None:
            _push_inside(lc, built.settings.duration)  # a walk's duration is known only now
        _check_primary_tasks(lc, i, built)
    lc.seed_keys = seed_keys


def _check_primary_tasks(lc: LoadedCampaign, i: int, built: RunSpec) -> None:
    """A primary ``rms:<task>`` / ``max:<task>`` names a task of variant ``i``'s scenario, for
    the first variant and the variant the entry compares with it."""
    from mptc.run.recorders import row_metadata

    name = lc.spec.variants[i].name
    wanted = [(j, p) for j, p in enumerate(lc.spec.primary) if not isinstance(p, str)
              and p.metric.startswith(("rms:", "max:")) and (i == 0 or p.variant == name)]  # fmt: skip
    if not wanted:
        return
    tasks = sorted(set(row_metadata(built.stack)["task_row_owner"].tolist()))
    for j, p in wanted:
        if p.metric[4:] not in tasks:
            raise ScenarioError(
                f"primary metric {p.metric!r}: variant {name!r} has no task "
                f"{p.metric[4:]!r}; its tasks: {tasks}", lc.file, f"primary[{j}].metric"
            )  # fmt: skip


def _check_plant_names(lc: LoadedCampaign, keys: list[str]) -> None:
    """The joints and links the plant perturbations name exist in the robot: ScenarioError
    at the first such perturbation otherwise."""
    from mptc.scenarios.build_robot import build_robot
    from mptc.scenarios.build_simulator import plant_errors

    variant = lc.spec.variants[0]
    scenario = _load(lc, lc.overrides(variant, lc.sample(0)), "variants[0]")
    try:
        plant_errors(scenario.simulator.plant, build_robot(scenario.robot, lc.scenario_file),
                     lc.scenario_file)  # fmt: skip
    except ScenarioError as exc:
        key = next((k for k in keys if exc.key is not None and k.startswith(exc.key)), keys[0])
        inner = str(exc).removeprefix(f"{lc.scenario_file}: ")
        raise ScenarioError(f"the base scenario refuses it: {inner}", lc.file,
                            f"perturbations.{key}") from None  # fmt: skip


def _random_sections(scenario: S.Scenario) -> list[str]:
    """The seed keys of the random sections ``scenario`` has."""
    out = []
    if scenario.simulator.sensor_noise is not None:
        out.append("simulator.sensor_noise.seed")
    if scenario.random_pushes is not None:
        out.append("random_pushes.seed")
    return out


def _check_pushes(lc: LoadedCampaign, scenario: S.Scenario, key: str) -> None:
    rp = scenario.random_pushes
    if rp is None or scenario.duration is None:
        return
    span = (rp.end if rp.end is not None else scenario.duration) - rp.start
    if rp.rate * span > MAX_RANDOM_PUSHES:
        raise ScenarioError(
            f"random_pushes would build ~{rp.rate * span:.3g} pushes per trial (rate "
            f"{rp.rate:g}/s over {span:g} s); at most {MAX_RANDOM_PUSHES}: lower the rate or "
            "the interval",
            lc.file,
            key,
        )


def _push_inside(lc: LoadedCampaign, duration: float) -> None:
    """The campaign's push ends before the run does, wherever its start is drawn."""
    p = lc.spec.push
    assert p is not None
    last = max(p.start.support())
    if last + p.duration > duration:
        raise ScenarioError(
            f"the push can start at {last:g} s and end at {last + p.duration:g} s, after the "
            f"run ({duration:g} s): it would not be applied in full; give a start range inside "
            "the run (a normal needs max)",
            lc.file,
            "push.start",
        )


def _check_push(lc: LoadedCampaign, base: S.Scenario, common: list[str]) -> None:
    """The campaign's push: a frame of the robot, a start inside the run, a force >= 0."""
    from mptc.scenarios.build_robot import build_robot

    p = lc.spec.push
    assert p is not None
    duration = lc.spec.duration if lc.spec.duration is not None else base.duration
    starts = p.start.support()
    if min(starts) < 0:
        raise ScenarioError(
            f"the push can start at {min(starts):g} s, before the run; give start >= 0 "
            "(a normal needs min)",
            lc.file,
            "push.start",
        )
    if duration is not None:
        _push_inside(lc, duration)
    if min(p.force.support()) < 0:
        raise ScenarioError(
            f"the push force is a magnitude [N] and can be drawn {min(p.force.support()):g}; "
            "give a range >= 0 (a normal needs min: 0)",
            lc.file,
            "push.force",
        )
    frames = {f.name for f in build_robot(base.robot, lc.scenario_file).model.frames}
    if p.frame not in frames:
        raise ScenarioError(f"unknown frame {p.frame!r} of the robot {base.robot!r}", lc.file,
                            "push.frame")  # fmt: skip
