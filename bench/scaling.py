"""Tick latency against robot size: p50 / p99 / max of ``controller.compute`` for robots from
6 to 50 DoF, each with the stack of its built-in scenario.

Each robot's controller is the one ``mptc run`` builds for its scenario
(``loader.load(name)`` + ``loader.build``: tasks, gains, weighting, contacts, solver as in
``src/mptc/scenarios/*.yaml``); it is timed at 50 fixed-seed states near the scenario's start,
q = integrate(q0, 0.01 N(0,1)), v = 0.1 N(0,1), visited in turn, t advancing by 1 ms from 0,
after a warm-up. Robots (``--robots`` picks some):

* talos_left_leg (fixed base, nv 6: ``fixed-base-regulation``), ur5 (fixed base, nv 6: a
  scenario made here, 6-D tool0 task + posture, pseudo-inverse solver), panda (nv 7:
  ``panda-grab``);
* solo12, go2 (quadrupeds, nv 18: ``solo12-stand``, ``go2-stand``, QP with 4 point contacts);
* g1 (nv 35), romeo (nv 37), talos (nv 38): ``*-stand``, QP with two sole contacts;
* talos_full (nv 50, a user URDF: example-robot-data's ``talos_full_v2.urdf``, Talos with its
  hands and grippers, 44 actuated joints): the ``talos-stand`` scenario with ``robot:``
  replaced by that file (``half_sitting`` from talos.srdf; the extra hand joints in the
  upper-body posture task, whose ``gripper_*`` pattern covers them).

Printed: robot, nv, task rows, n_u (QP variables; joint torques for the pseudo-inverse
solver), solver, p50, p99, max [us], rows x nv. Written: ``bench/results/scaling.json`` (the
figures, mptc commit, python / numpy / pin versions, nproc, BLAS pools) and
``bench/results/scaling.png`` (log-log p50 and p99 against rows x nv). Like the tick benches
it runs without OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE.

    python bench/scaling.py                # 10,000 ticks per robot
    python bench/scaling.py --quick        # 2,000 ticks per robot (< 3 min)
    python bench/scaling.py --robots talos talos_full --n 20000
"""

from __future__ import annotations

import argparse
import copy
import json
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"

#: robot -> built-in scenario name, or a function giving the scenario mapping
SCENARIOS: dict[str, str] = {
    "talos_left_leg": "fixed-base-regulation",
    "ur5": "<ur5>",
    "panda": "panda-grab",
    "solo12": "solo12-stand",
    "go2": "go2-stand",
    "g1": "g1-stand",
    "romeo": "romeo-stand",
    "talos": "talos-stand",
    "talos_full": "<talos_full>",
}


def _ur5_scenario() -> dict:
    """UR5 (no built-in scenario): a 6-D task on tool0 and a light posture task, PWOW,
    the default pseudo-inverse solver, Pinocchio's simulator."""
    return {
        "name": "ur5-regulation",
        "robot": "ur5",
        "duration": 1.0,
        "weighting": "pwow",
        "initial_state": {"q": "reference"},
        "simulator": {"type": "pinocchio", "dt": 0.001, "integrator": "rk4"},
        "tasks": [
            {"name": "tool", "type": "cartesian", "frame": "tool0",
             "K": [1000, 1000, 1000, 100, 100, 100], "D": [60, 60, 60, 10, 10, 10],
             "weight": 1.0},
            {"name": "posture", "type": "joint", "joints": ["*"], "K": 10, "D": 1,
             "weight": 0.1},
        ],
    }  # fmt: skip


def _talos_full_scenario() -> dict:
    from mptc.scenarios import loader

    raw = loader.parse_yaml(loader.read_text(loader.scenario_path("talos-stand")), "talos-stand")
    raw = copy.deepcopy(raw)
    raw["name"] = "talos-full-stand"
    raw["robot"] = {
        "file": "example-robot-data/talos_data/robots/talos_full_v2.urdf",
        "base": "floating",
        "srdf": "example-robot-data/talos_data/srdf/talos.srdf",
        "reference": "half_sitting",
    }
    return raw


def build(robot: str):
    """(Built, scenario label) of ``robot``'s scenario (module docstring)."""
    from mptc.scenarios import loader

    name = SCENARIOS[robot]
    if name == "<ur5>":
        sc, f = loader.load(_ur5_scenario())
        label = "ur5 (made here)"
    elif name == "<talos_full>":
        sc, f = loader.load(_talos_full_scenario())
        label = "talos-stand on talos_full_v2.urdf"
    else:
        sc, f = loader.load(name)
        label = name
    return loader.build(sc, f), label


def states(model, q0, n: int = 50, seed: int = 7, q_scale: float = 0.01, v_scale: float = 0.1):
    import pinocchio as pin

    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        q = pin.integrate(model.model, q0, q_scale * rng.standard_normal(model.nv))
        out.append((q, v_scale * rng.standard_normal(model.nv)))
    return out


def bench(robot: str, n: int, warmup: int) -> dict:
    from _timing import summary

    built, label = build(robot)
    ctrl, model = built.controller, built.model
    sts = states(model, built.q0)
    k = len(sts)
    pc = time.perf_counter
    for i in range(warmup):
        q, v = sts[i % k]
        ctrl.compute(q, v, 1e-3 * i)
    ts = np.empty(n)
    ok = 0
    for i in range(n):
        q, v = sts[i % k]
        t = 1e-3 * i
        t0 = pc()
        r = ctrl.compute(q, v, t)
        ts[i] = pc() - t0
        ok += r.status == "ok"
    ts *= 1e6
    solver = ctrl.solver
    rows = int(ctrl.stack.dim)
    return {
        "robot": robot,
        "scenario": label,
        "nv": int(model.nv),
        "n_act": int(model.n_act),
        "rows": rows,
        "n_u": int(getattr(solver, "n_u", model.n_act)),
        "solver": type(solver).__name__,
        "rows_x_nv": rows * int(model.nv),
        "ok": ok / n,
        **summary([ts]),
    }


def mptc_commit() -> str:
    try:
        out = subprocess.run(
            ["git", "-C", str(HERE), "describe", "--always", "--dirty", "--abbrev=12"],
            capture_output=True, text=True, check=True,
        )  # fmt: skip
        return out.stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def plot(results: list[dict], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = np.array([r["rows_x_nv"] for r in results], float)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for key, mk in (("p50", "o"), ("p99", "s")):
        y = np.array([r[key] for r in results])
        ax.loglog(x, y, mk, label=key)
        for xi, yi, r in zip(x, y, results, strict=True):
            if key == "p50":
                ax.annotate(r["robot"], (xi, yi), textcoords="offset points", xytext=(4, -10),
                            fontsize=7)  # fmt: skip
        if len(x) >= 2:
            c = np.polyfit(np.log(x), np.log(y), 1)
            xx = np.geomspace(x.min(), x.max(), 50)
            ax.loglog(xx, np.exp(np.polyval(c, np.log(xx))), "--", lw=0.8,
                      label=f"{key} fit ~ (rows x nv)^{c[0]:.2f}")  # fmt: skip
    ax.set_xlabel("task rows x nv")
    ax.set_ylabel("tick [us]")
    ax.set_title(title, fontsize=9)
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--n", type=int, default=10_000, help="timed ticks per robot (10,000)")
    p.add_argument("--quick", action="store_true", help="2,000 ticks per robot (< 3 min)")
    p.add_argument("--warmup", type=int, default=300, help="untimed ticks first (300)")
    p.add_argument("--robots", nargs="+", default=list(SCENARIOS), choices=list(SCENARIOS))
    p.add_argument("--out", default=str(RESULTS), help="folder for scaling.json / .png")
    p.add_argument("--keep-env", action="store_true", help="keep OPENBLAS_CORETYPE/_L2_SIZE")
    p.add_argument(
        "--blas-threads", type=int, default=None,
        help="limit the BLAS pools to N threads around the timing (threadpoolctl); default: "
        "as the user's environment leaves them",
    )  # fmt: skip
    a = p.parse_args(argv)
    from _timing import (
        LATENCY_HEADER,
        blas_limit,
        blas_report,
        calibration_ms,
        fmt_latency,
        header,
        reexec_clean,
    )

    reexec_clean(a.keep_env)
    n = 2000 if a.quick else a.n
    header(argv)
    import pinocchio as pin

    t_start = time.monotonic()
    print(
        f"{'robot':15s} {'nv':>3s} {'rows':>4s} {'n_u':>4s} {'solver':11s} {LATENCY_HEADER} "
        f"{'rows*nv':>8s}   [us per controller.compute; {n} ticks each"
        + (f"; BLAS limited to {a.blas_threads} thread(s)]" if a.blas_threads else "]")
    )
    results = []
    for robot in a.robots:
        with blas_limit(a.blas_threads):
            r = bench(robot, n, a.warmup)
        results.append(r)
        print(
            f"{robot:15s} {r['nv']:3d} {r['rows']:4d} {r['n_u']:4d} {r['solver']:11s} "
            f"{fmt_latency(r)} {r['rows_x_nv']:8d}"
            + (f"   (status ok {100 * r['ok']:.0f} %)" if r["ok"] < 1 else ""),
            flush=True,
        )
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    meta = {
        "mptc_commit": mptc_commit(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "pin": pin.__version__,
        "nproc": __import__("os").cpu_count(),
        "machine": platform.machine(),
        "blas": blas_report(),
        "calibration_ms": calibration_ms(),
        "ticks_per_robot": n,
        "blas_threads_limit": a.blas_threads,
        "states": "q = integrate(q0, 0.01 N(0,1)), v = 0.1 N(0,1), 50 states, seed 7",
        "command": "python " + " ".join([sys.argv[0], *(argv if argv is not None else sys.argv[1:])]),
        "wall_s": time.monotonic() - t_start,
    }  # fmt: skip
    (out / "scaling.json").write_text(json.dumps({"meta": meta, "results": results}, indent=2))
    plot(results, out / "scaling.png",
         f"mptc tick vs size ({n} ticks/robot, nproc {meta['nproc']}, {meta['mptc_commit']})")  # fmt: skip
    print(f"wrote {out / 'scaling.json'} and {out / 'scaling.png'} "
          f"({meta['wall_s']:.0f} s)")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
