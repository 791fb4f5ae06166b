"""`mptc new --base floating` on every floating-base robot example-robot-data ships (issue 21).

For each robot file: write the standing starter (``mptc new NAME --robot FILE --base
floating``, the CLI), ``mptc check`` it (StabilityWarning lines) and run the file as written
for 5 s with ``mptc run FILE --out DIR`` (the row's numbers are its metrics.json). Prints a
Markdown table (docs/starters.md) and writes the raw rows as JSON:

    python bench/floating_starters.py                      # all robots (~10 min on one core)
    python bench/floating_starters.py go2 solo             # files whose name contains these
    python bench/floating_starters.py --json out.json      # also write the rows

The robots: every URDF of example-robot-data whose robot is loaded with a free flyer
(:data:`FLOATING_BASE_FILES`: humanoids, quadrupeds, bipeds, a centaur, a wheeled base and
the drones; Cassie ships SDF files only, which mptc does not read); a robot the starter
cannot stand says why (``skipped``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).parent))

from _robots import METRIC_KEYS  # noqa: E402

#: example-robot-data files (relative to mptc.robots.robots_dir()) with a floating base
FLOATING_BASE_FILES = [
    # humanoids and bipeds
    "talos_data/robots/talos_reduced.urdf",
    "talos_data/robots/talos_full_v2.urdf",
    "talos_data/robots/talos_reduced_box.urdf",
    "talos_data/robots/talos_reduced_corrected.urdf",
    "talos_data/robots/talos_full_v2_box.urdf",
    "g1_description/urdf/g1_29dof_rev_1_0.urdf",
    "g1_description/urdf/g1_29dof_with_hand_rev_1_0.urdf",
    "romeo_description/urdf/romeo_small.urdf",
    "romeo_description/urdf/romeo.urdf",
    "romeo_description/urdf/romeo_laas_small.urdf",
    "icub_description/robots/icub_reduced.urdf",
    "icub_description/robots/icub.urdf",
    "simple_humanoid_description/urdf/simple_humanoid.urdf",
    "simple_humanoid_description/urdf/simple_humanoid_classical.urdf",
    "alex_description/urdf/alex_nub_hands.urdf",
    "alex_description/urdf/alex_psyonic_hands.urdf",
    "alex_description/urdf/alex_sake_hands.urdf",
    "alexander_description/urdf/alexander_v1.lowerBodyOnly.urdf",
    "human_description/robots/human.urdf",
    "bolt_description/robots/bolt.urdf",
    # quadrupeds
    "a1_description/urdf/a1.urdf",
    "anymal_b_simple_description/robots/anymal.urdf",
    "anymal_c_simple_description/urdf/anymal.urdf",
    "b1_description/urdf/b1.urdf",
    "b1_description/urdf/b1-z1.urdf",
    "go1_description/urdf/go1.urdf",
    "go2_description/urdf/go2.urdf",
    "hyq_description/robots/hyq_no_sensors.urdf",
    "laikago_description/urdf/laikago.urdf",
    "solo_description/robots/solo.urdf",
    "solo_description/robots/solo12.urdf",
    "quadruped_description/urdf/quadruped.urdf",
    "centauro_description/urdf/centauro.urdf",
    # not legged: the starter says so
    "pr2_description/urdf/pr2.urdf",
    "iris_description/robots/iris.urdf",
    "iris_description/robots/iris_simple.urdf",
    "borinot_description/urdf/borinot_flying_arm_2.urdf",
    "hextilt_description/urdf/hextilt_flying_arm_5.urdf",
    "hector_description/robots/quadrotor_base.urdf",
]


def _warnings(path: Path) -> list[str]:
    """The StabilityWarning lines ``mptc check FILE`` prints (its closed-loop verdict, in
    double and, for a walk, single support, and the per-task estimate), as a user sees them."""
    out = mptc_cli("check", str(path), cwd=path.parent)
    return [ln for ln in (out.stdout + out.stderr).splitlines() if "StabilityWarning" in ln]


#: the run's metrics.json keys in a row
RUN_KEYS = (*METRIC_KEYS, "duration_s")


def mptc_cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    """``mptc ARGS`` in ``cwd`` as a user types it (this interpreter, this checkout's
    package first on the path); stdout and stderr captured."""
    env = dict(os.environ)
    src = str(Path(__file__).resolve().parents[1] / "src")
    env["PYTHONPATH"] = os.pathsep.join([src, *filter(None, [env.get("PYTHONPATH")])])
    return subprocess.run(
        [sys.executable, "-m", "mptc.cli", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )


def run_metrics(path: Path, out: Path, *extra: str, written: str = "metrics.json") -> dict:
    """``mptc run PATH --out OUT --no-plots --quiet EXTRA`` and the JSON file ``written`` it
    wrote into OUT (several controllers: "comparison.json"); RuntimeError with the CLI's
    error when it fails or writes none."""
    res = mptc_cli(
        "run", str(path), "--out", str(out), "--no-plots", "--quiet", *extra, cwd=out.parent
    )
    metrics = out / written
    if res.returncode != 0 or not metrics.is_file():
        tail = (res.stderr.strip().splitlines() or ["no output"])[-1]
        raise RuntimeError(f"mptc run {path.name} exited {res.returncode}: {tail}")
    return json.loads(metrics.read_text())


def evaluate(rel: str, duration: float = 5.0, folder: Path | None = None) -> dict:
    """One robot file: ``mptc new NAME --robot FILE --base floating``, ``mptc check`` on the
    file as written and ``mptc run`` of it for ``duration`` s (with an output folder: the
    row is read from its metrics.json). Keys: ``robot``, ``nv``, ``mass_kg``, ``feet`` (e.g.
    "2 surface"), ``posture``, ``inertias_repaired`` (the starter wrote
    ``repair_inertias: true``), ``warnings``, and the run's :data:`RUN_KEYS` and
    ``seconds``; or ``skipped`` (the reason `mptc new` gives)."""
    import pinocchio as pin

    from mptc import robots
    from mptc.errors import MptcError
    from mptc.starter_floating import design_floating

    path_in = robots.robots_dir() / rel
    name = Path(rel).stem.replace(".", "_")
    out: dict = {"robot": rel}
    folder = Path(tempfile.mkdtemp()) if folder is None else folder
    new = mptc_cli(
        "new", name, "--robot", str(path_in), "--base", "floating", "--force", cwd=folder
    )
    path = folder / f"{name}.yaml"
    if new.returncode != 0:
        err = new.stderr.strip().splitlines()[-1] if new.stderr.strip() else "no output"
        why = err.removeprefix("mptc: error: ").replace(f"{robots.robots_dir()}/", "")
        return {**out, "skipped": why[:200]}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model = robots.load(str(path_in), floating_base=True, lock_massless=True)
            design = design_floating(model)
    except MptcError as exc:  # cannot happen after `mptc new` succeeded, but say so
        return {**out, "skipped": str(exc).splitlines()[0][:200]}
    kinds = sorted({f.kind for f in design.feet})
    text = path.read_text()
    out.update(
        nv=model.nv,
        mass_kg=float(pin.computeTotalMass(model.model)),
        feet=f"{len(design.feet)} {'/'.join(kinds)}",
        posture=design.reference or "flat feet (no SRDF)",
        locked_joints=len(model.locked_joints),
        inertias_repaired="repair_inertias: true" in text,
    )
    t0 = time.perf_counter()
    out["warnings"] = _warnings(path)
    try:
        m = run_metrics(path, folder / f"{name}-run", "--set", f"duration={duration}")
    except RuntimeError as exc:  # the table says so, the other robots still run
        return {**out, "skipped": f"the starter as written does not run: {exc}"[:200]}
    out.update({k: m.get(k) for k in RUN_KEYS}, seconds=time.perf_counter() - t0)
    return out


def _fmt(x: object, spec: str = ".3g") -> str:
    return "-" if x is None else format(x, spec)


def table(rows: list[dict]) -> str:
    """The Markdown table of :func:`evaluate` rows."""
    lines = [
        "| robot file | nv | mass [kg] | feet | posture | check | 5 s run: fell | QP failures "
        "| max CoM error [m] | torque over limit [Nm] | joint-limit violation [rad] |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if "skipped" in r:
            lines.append(f"| {r['robot']} | | | | | cannot: {r['skipped']} | | | | | |")
            continue
        check = "ok" if not r["warnings"] else f"{len(r['warnings'])} warning(s)"
        if r.get("inertias_repaired"):
            check += " (inertias repaired)"
        if r.get("locked_joints"):
            check += f" ({r['locked_joints']} massless joints locked)"
        fell = "diverged" if r["diverged"] else ("yes" if r["fell"] else "no")
        lines.append(
            f"| {r['robot']} | {r['nv']} | {r['mass_kg']:.1f} | {r['feet']} | {r['posture']} | "
            f"{check} | {fell} | {r['qp_failures']} | {_fmt(r['max_com_error_m'])} | "
            f"{_fmt(r['max_torque_over_limit_Nm'])} | {_fmt(r['max_joint_limit_violation_rad'])} |"
        )
    return "\n".join(lines)


def _commit() -> str:
    try:
        return subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
            cwd=Path(__file__).parent,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def main(argv: list[str]) -> None:
    out_json = None
    if "--json" in argv:
        i = argv.index("--json")
        out_json, argv = Path(argv[i + 1]), argv[:i] + argv[i + 2 :]
    chosen = [f for f in FLOATING_BASE_FILES if not argv or any(a in f for a in argv)]
    rows = []
    for rel in chosen:
        r = evaluate(rel)
        rows.append(r)
        print(f"{rel}: {r.get('seconds', 0):.1f} s {r.get('skipped', '')}", file=sys.stderr)
    print(table(rows))
    if out_json is not None:
        out_json.write_text(json.dumps({"commit": _commit(), "rows": rows}, indent=1))


if __name__ == "__main__":
    main(sys.argv[1:])
