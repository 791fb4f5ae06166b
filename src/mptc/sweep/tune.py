"""Fair gains, second arm (issue 18 item 6): every controller tuned by the same automated
procedure, on the nominal plant, with the same budget (``mptc sweep tune CAMPAIGN``).

The procedure, the same for every variant of the campaign:

1. **One knob.** A gain scale s multiplies every task's stiffness K by s and its damping D by
   sqrt(s) (a ``damping_ratio`` task keeps its ratio: its D follows K; hand-set ``id_gains``
   are scaled alike, kp by s and kd by sqrt(s)). Every task's closed-loop bandwidth grows by
   sqrt(s) and its damping ratio stays. An ID law matched to MPTC's impedance (kp =
   Lambda^-1 K) stays matched, so MPTC and ID are tuned along the same one-parameter family.
2. **The budget.** Every variant runs the same candidate scales (:data:`SCALES`, a geometric
   grid around the campaign's own gains) on the same tuning trials (``--tuning-trials``,
   default :data:`TUNING_TRIALS`): scales x trials simulated trials per variant.
3. **The tuning trials.** The nominal plant: the campaign's base, ``set`` and duration
   without any perturbation; only the campaign's push, if it has one, drawn from a *tuning
   seed* (a stable hash of ``tune:<seed>``), so no tuning trial shares a push with an
   evaluation trial. The trials are an ordinary campaign (``<out>/tuning``: rows, report,
   resume, fingerprint).
4. **The score.** Candidates are ranked by tuning trials survived (more is better), then by
   a cost (lower is better): the mean, over the survived trials, of every task's
   ``rms:<task>`` and of ``torque_hf_ms_Nm2``, each divided by the median of that column over
   all of the variant's survived tuning trials (dimensionless: tracking and vibration weigh
   alike). Ties go to the scale nearest 1 (the campaign's own gains).
5. **The result.** ``<out>/tuning.json`` (every candidate's survivals and cost, the chosen
   scale per variant) and ``<out>/<name>-tuned.yaml``: the campaign with each variant's tasks
   at its chosen scale (a ``tasks=`` edit appended to its ``set``), name ``<name>-tuned``, to
   run as any campaign (its evaluation trials use the campaign's own seed).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from mptc.errors import ConfigurationError
from mptc.extras import needs
from mptc.sweep.campaign import LoadedCampaign, Variant, key_hash, load_campaign

with needs("sweep"):
    import yaml

#: the candidate gain scales (K x s, D x sqrt(s)) of every variant
SCALES = (0.25, 0.5, 1.0, 2.0, 4.0)
#: tuning trials per candidate (nominal plant, the campaign's push from the tuning seed)
TUNING_TRIALS = 4


def tuning_seed(seed: int) -> int:
    """The seed of the tuning trials: disjoint from the campaign's (its own entropy)."""
    return key_hash(f"tune:{seed}")


def _scaled(x: Any, s: float) -> Any:
    """A gain (number, diagonal, matrix) times ``s``."""
    if isinstance(x, list):
        return [_scaled(v, s) for v in x]
    return float(x) * s


def scaled_tasks(lc: LoadedCampaign, variant: Variant, s: float) -> list[dict[str, Any]]:
    """``variant``'s task mappings on the nominal plant (the walking stack expanded) with K x s,
    D x sqrt(s), id_gains kp x s, kd x sqrt(s)."""
    from mptc.scenarios import loader

    edits = [*lc.spec.set, *variant.set]
    scenario = loader.load(lc.scenario, edits)[0]
    out = []
    for t in scenario.tasks:
        d = t.model_dump(mode="json", exclude_unset=True)
        d["K"] = _scaled(t.K, s)
        if t.D is not None:
            d["D"] = _scaled(t.D, math.sqrt(s))
        if t.id_gains is not None:
            d["id_gains"] = {"kp": _scaled(t.id_gains.kp, s),
                             "kd": _scaled(t.id_gains.kd, math.sqrt(s))}  # fmt: skip
        out.append(d)
    return out


def tasks_edit(tasks: list[dict[str, Any]]) -> str:
    """The ``--set`` edit that replaces a scenario's tasks with ``tasks``."""
    return "tasks=" + yaml.safe_dump(tasks, default_flow_style=True, width=10**6).strip()


def candidate_name(variant: str, s: float) -> str:
    return f"{variant}-x{s:g}"


def _check(scales: tuple[float, ...], trials: int) -> None:
    if not scales or any(not (isinstance(s, int | float) and 0 < s < math.inf) for s in scales):
        raise ConfigurationError(f"gain scales must be numbers > 0, got {list(scales)}")
    if len(set(scales)) != len(scales):
        raise ConfigurationError(f"a gain scale is listed twice: {list(scales)}")
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise ConfigurationError(f"tuning trials must be a whole number >= 1, got {trials!r}")


def tuning_campaign(lc: LoadedCampaign, scales: tuple[float, ...], trials: int) -> dict[str, Any]:
    """The campaign of the tuning trials (module docstring, steps 2-3): one variant per
    campaign variant and scale, no perturbations, the push from the tuning seed."""
    spec = lc.spec
    variants = [{"name": candidate_name(v.name, s), "controller": v.controller,
                 "set": [*v.set, tasks_edit(scaled_tasks(lc, v, s))]}
                for v in spec.variants for s in scales]  # fmt: skip
    out: dict[str, Any] = {
        "name": f"{spec.name}-tuning",
        "description": f"tuning trials of {spec.name} (mptc.sweep.tune): nominal plant, gain "
        f"scales {list(scales)}",
        "scenario": scenario_of(lc),
        "set": list(spec.set),
        "trials": trials,
        "seed": tuning_seed(spec.seed),
        "hf_cutoff_hz": spec.hf_cutoff_hz,
        "variants": variants,
    }
    if spec.duration is not None:
        out["duration"] = spec.duration
    if spec.push is not None:
        out["push"] = spec.push.model_dump(mode="json", exclude_none=True)
    return out


def scenario_of(lc: LoadedCampaign) -> str:
    """The campaign's scenario as a campaign written elsewhere can name it: a file next to
    the campaign by its absolute path, a built-in name (or an absolute path) as given."""
    near = Path(lc.file).parent / lc.spec.scenario
    return str(near.resolve()) if near.is_file() else lc.spec.scenario


def _cost_columns(rows: list[dict[str, Any]]) -> list[str]:
    cols = {k for r in rows for k in r if k.startswith("rms:")}
    return sorted(cols) + ["torque_hf_ms_Nm2"]


def score(rows: list[dict[str, Any]], variant: str, scales: tuple[float, ...]) -> list[dict]:
    """Per scale: tuning trials run, survived, cost (module docstring, step 4), best first."""
    mine = {s: [r for r in rows if r["variant"] == candidate_name(variant, s)] for s in scales}
    alive = [r for rs in mine.values() for r in rs if r.get("survived")]
    cols = _cost_columns(alive)
    ref = {c: float(np.median([r[c] for r in alive if c in r])) for c in cols
           if any(c in r for r in alive)}  # fmt: skip
    ref = {c: v for c, v in ref.items() if math.isfinite(v) and v > 0}
    out = []
    for s, rs in mine.items():
        ok = [r for r in rs if r.get("survived")]
        terms = [r[c] / ref[c] for r in ok for c in ref if c in r and math.isfinite(r[c])]
        out.append({"scale": s, "trials": len(rs), "survived": len(ok),
                    "cost": float(np.mean(terms)) if terms else math.inf})  # fmt: skip
    out.sort(key=lambda e: (-e["survived"], e["cost"], abs(math.log(e["scale"]))))
    return out


def tuned_campaign(lc: LoadedCampaign, chosen: dict[str, float]) -> dict[str, Any]:
    """The campaign with each variant's tasks at its chosen scale (step 5)."""
    raw = lc.spec.model_dump(mode="json", exclude_none=True)
    raw["name"] = f"{lc.spec.name}-tuned"
    raw["scenario"] = scenario_of(lc)
    scales = ", ".join(f"{k} x{v:g}" for k, v in chosen.items())
    raw["description"] = (f"{lc.spec.name} with every variant's gains tuned by "
                          f"`mptc sweep tune` (K x s, D x sqrt(s)): {scales}")  # fmt: skip
    for v, vr in zip(lc.spec.variants, raw["variants"], strict=True):
        vr["set"] = [*v.set, tasks_edit(scaled_tasks(lc, v, chosen[v.name]))]
    if not raw.get("primary"):
        raw.pop("primary", None)
    return raw


def tune(
    name_or_path: str,
    out: str | Path | None = None,
    scales: tuple[float, ...] = SCALES,
    trials: int = TUNING_TRIALS,
    workers: int | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Run the procedure of the module docstring; returns the content of ``tuning.json``
    (``{"campaign", "scales", "trials", "seed", "variants": {name: {"chosen", "candidates"}},
    "tuned": path of the tuned campaign}``). Resumes like any campaign (``<out>/tuning``)."""
    from mptc.sweep import run_campaign
    from mptc.sweep.store import TrialStore

    scales = tuple(scales)
    _check(scales, trials)
    lc = load_campaign(name_or_path)
    dest = Path(out) if out is not None else Path("runs") / f"tune-{lc.name}"
    dest.mkdir(parents=True, exist_ok=True)
    tc = dest / f"{lc.name}-tuning.yaml"
    tc.write_text(yaml.safe_dump(tuning_campaign(lc, scales, trials), sort_keys=False,
                                 width=10**6), encoding="utf-8")  # fmt: skip
    folder, _ = run_campaign(str(tc), dest / "tuning", workers=workers, progress=progress)
    rows = [r for r in TrialStore(folder).rows() if r.get("survived") is not None]
    result: dict[str, Any] = {"campaign": lc.name, "scales": list(scales), "trials": trials,
                              "seed": tuning_seed(lc.spec.seed), "variants": {}}  # fmt: skip
    for v in lc.spec.variants:
        cands = score(rows, v.name, scales)
        result["variants"][v.name] = {"chosen": cands[0]["scale"], "candidates": cands}
    chosen = {k: e["chosen"] for k, e in result["variants"].items()}
    tuned = dest / f"{lc.name}-tuned.yaml"
    tuned.write_text(
        "# GENERATED by `mptc sweep tune` (mptc.sweep.tune): every variant's gains at the scale "
        "its tuning trials chose; tuning.json has every candidate.\n"
        + yaml.safe_dump(tuned_campaign(lc, chosen), sort_keys=False, width=10**6),
        encoding="utf-8",
    )
    result["tuned"] = str(tuned)
    (dest / "tuning.json").write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")
    return result


def format_result(result: dict[str, Any]) -> str:
    """A markdown table of :func:`tune`'s candidates per variant (the chosen one marked)."""
    lines = ["| variant | scale | survived | cost | chosen |", "|---|---|---|---|---|"]
    for name, e in result["variants"].items():
        for c in sorted(e["candidates"], key=lambda c: c["scale"]):
            mark = "**yes**" if c["scale"] == e["chosen"] else ""
            lines.append(f"| {name} | {c['scale']:g} | {c['survived']}/{c['trials']} | "
                         f"{c['cost']:.3f} | {mark} |")  # fmt: skip
    return "\n".join(lines)
