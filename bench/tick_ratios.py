"""Ratios of issue 20, measured side by side in one process (alternating, same states).

* fixed base: ``Controller.compute`` of talos_left_leg (3 tasks: two JointTasks and a 6-D
  foot task, within the effort limits, as bench/bench_tick.py, at states near the reference
  posture, q = q_ref + 0.05 N(0,1), v = 0.1 N(0,1), where eq. 36 meets the limits) against Pinocchio's
  ``computeAllTerms`` + ``aba`` on the same leg and states;
* joint limits: the talos-stand controller with ``solver.joint_limits`` on against off, at
  near-standing states (q = q_ref + 0.005 N(0,1) on the manifold, v = 0.05 N(0,1)), and in
  the closed loop: 2 s runs of talos-stand with each, alternating, three of each
  (``--loop-runs``; every tick's time, ``log["tick_us_all"]``).

* BLAS switch: the compiled Talos balance QP tick (bench/bench_qp_tick.py's stack, near-
  standing states) as it runs (no per-tick BLAS switch: its matrices stay below OpenBLAS's
  one-thread threshold, ``mptc.threads.needs_limit``) against the same tick forced inside
  ``one_blas_thread``, idle and beside a second mptc process (``_timing.Load``).

* compiled rows: the same Talos QP tick and the talos_left_leg / panda ticks of
  bench/bench_tick.py with the built-in tasks' rows written in the compiled dynamics call (as
  it runs) against the same controllers writing every row in Python (``write_rows``), blocks
  of 500 ticks alternating;
* stages: the Talos QP tick's stages each timed alone at the same states (the dynamics call
  with the rows, its C++ part, the references, the stacked terms, the kernel's part of them,
  the solve stage) and the whole tick: where the time goes.

p50 / p99 / max [us] over ``--n`` ticks each (default 10,000).

    python bench/tick_ratios.py [--n 10000] [--only fixed,limits,loop,blas,rows,stages]
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import time

import numpy as np
from _timing import Load, header, reexec_clean


def _stats(x: list[float]) -> str:
    a = np.array(x) * 1e6
    return f"p50 {np.median(a):7.1f}  p99 {np.percentile(a, 99):7.1f}  max {a.max():8.1f}"


def alternate(fns: dict, states: list, n: int) -> dict[str, list[float]]:
    pc = time.perf_counter
    out: dict[str, list[float]] = {k: [] for k in fns}
    for i in range(300):
        for f in fns.values():
            f(*states[i % len(states)], 1e-3 * i)
    for i in range(n):
        q, v = states[i % len(states)]
        for k, f in fns.items():
            t0 = pc()
            f(q, v, 1e-3 * i)
            out[k].append(pc() - t0)
    return out


def alternate_blocks(fns: dict, states: list, n: int, block: int = 500) -> dict[str, list[float]]:
    """As :func:`alternate`, in blocks of ``block`` ticks of each (a switch of the BLAS pools
    disturbs the tick after it, whichever controller that is)."""
    pc = time.perf_counter
    out: dict[str, list[float]] = {k: [] for k in fns}
    i = 0
    while i < n:
        for k, f in fns.items():
            for j in range(i, min(i + block, n)):
                q, v = states[j % len(states)]
                t0 = pc()
                f(q, v, 1e-3 * j)
                out[k].append(pc() - t0)
        i += block
    return out


def fixed_base(n: int) -> None:
    import pinocchio as pin
    from bench_tick import build

    model, ctrl = build("talos_left_leg", limits=True)[:2]
    rng = np.random.default_rng(0)
    states = [
        (pin.integrate(model.model, model.q_reference, 0.05 * rng.standard_normal(model.nv)),
         0.1 * rng.standard_normal(model.nv))
        for _ in range(50)
    ]  # fmt: skip
    pm, pd = model.model, model.model.createData()
    tau0 = np.zeros(model.nv)

    def pinocchio(q, v, t):
        pin.computeAllTerms(pm, pd, q, v)
        pin.aba(pm, pd, q, v, tau0)

    t = alternate({"mptc": ctrl.compute, "pinocchio": pinocchio}, states, n)
    share = 1.0 - ctrl.solver.limited_ticks / (n + 300)
    r = np.median(t["mptc"]) / np.median(t["pinocchio"])
    print(f"[fixed base] talos_left_leg (nv {model.nv}), {n} ticks each, alternating")
    print(f"  mptc Controller.compute           {_stats(t['mptc'])}")
    print(f"  pin computeAllTerms + aba         {_stats(t['pinocchio'])}")
    print(f"  ratio p50 mptc / Pinocchio: {r:.2f}   (target <= 4); eq. 36 closed form on "
          f"{100 * share:.0f} % of the ticks")  # fmt: skip


def joint_limits(n: int) -> None:
    import pinocchio as pin

    from mptc.scenarios import loader

    built = {
        jl: loader.build(*loader.load("talos-stand", [f"solver.joint_limits={jl}"]))
        for jl in ("false", "true")
    }
    m = built["false"].model
    rng = np.random.default_rng(7)
    states = [
        (pin.integrate(m.model, m.q_reference, 0.005 * rng.standard_normal(m.nv)),
         0.05 * rng.standard_normal(m.nv))
        for _ in range(50)
    ]  # fmt: skip
    fns = {f"joint_limits={k}": b.controller.compute for k, b in built.items()}
    t = alternate(fns, states, n)
    print(f"[joint limits] talos-stand controller, {n} ticks each, alternating")
    for k in fns:
        print(f"  {k:20s} {_stats(t[k])}")
    solver = built["true"].controller.solver
    r = np.median(t["joint_limits=true"]) / np.median(t["joint_limits=false"])
    print(f"  ratio p50 on / off: {r:.2f}; with limits: {solver.relaxed} ticks relaxed, "
          f"{solver.failures} failed")  # fmt: skip


def closed_loop_joint_limits(runs: int) -> None:
    from mptc.run.loop import simulate
    from mptc.scenarios import loader

    print(f"[joint limits, closed loop] talos-stand, 2 s, {runs} runs of each, alternating")
    for _ in range(runs):
        for jl in ("false", "true"):
            built = loader.build(
                *loader.load("talos-stand", ["duration=2", f"solver.joint_limits={jl}"])
            )
            log = simulate(built, progress=False)
            t = log["tick_us_all"]
            print(
                f"  joint_limits={jl:5s} tick p50 {np.median(t):7.1f}  p99 "
                f"{np.percentile(t, 99):7.1f} us; solved by a QP: "
                f"{built.controller.solver.limited_ticks} of {t.size} ticks"
            )


def blas_switch(n: int) -> None:
    from bench_qp_tick import build, states

    model, auto = build()
    forced = build()[1]
    forced._needs_blas_limit = lambda lay: True  # the switch on every tick
    sts = states(model, q_scale=0.005, v_scale=0.05)
    fns = {"no switch (as it runs)": auto.compute, "switch every tick": forced.compute}
    for label in ("idle", "loaded"):
        with Load() if label == "loaded" else contextlib.nullcontext():
            t = alternate_blocks(fns, sts, n)
        print(f"[BLAS switch] talos QP tick, compiled, {n} ticks each, blocks of 500 "
              f"alternating, {label}")  # fmt: skip
        for k in fns:
            print(f"  {k:24s} {_stats(t[k])}")
        r = np.median(t["no switch (as it runs)"]) / np.median(t["switch every tick"])
        print(f"  ratio p50 no switch / switch: {r:.3f}")


def _python_rows(ctrl):
    """``ctrl`` with every task's rows written by its ``write_rows`` (the compiled dynamics
    call still runs, without the rows)."""
    dyn = ctrl.dynamics_pass
    dyn.update_with_rows = lambda q, v, lay, t: (dyn.update(q, v), None)
    return ctrl


def compiled_rows(n: int) -> None:
    import bench_qp_tick
    import bench_tick

    for name in ("talos QP", "talos_left_leg", "panda"):
        if name == "talos QP":
            model, ctrl = bench_qp_tick.build()
            ref = _python_rows(bench_qp_tick.build()[1])
            sts = bench_qp_tick.states(model, q_scale=0.005, v_scale=0.05)
        else:
            model, ctrl = bench_tick.build(name)
            ref = _python_rows(bench_tick.build(name)[1])
            sts = bench_tick.states(model)
        t = alternate_blocks({"compiled rows": ctrl.compute, "python rows": ref.compute}, sts, n)
        r = np.median(t["compiled rows"]) / np.median(t["python rows"])
        print(f"[compiled rows] {name}, {n} ticks each, blocks of 500 alternating")
        for k, x in t.items():
            print(f"  {k:14s} {_stats(x)}")
        print(f"  ratio p50 compiled / python rows: {r:.3f}")


def stages(n: int) -> None:
    from bench_qp_tick import build, states

    from mptc.linalg import TASK_INERTIA_EPS

    model, ctrl = build()
    sts = states(model, q_scale=0.005, v_scale=0.05)
    for i in range(300):
        ctrl.compute(*sts[i % len(sts)], 1e-3 * i)
    dyn, lay, k = ctrl.dynamics_pass, ctrl.stack.layout(), ctrl.backend
    rows = dyn._rows
    refs = rows.references(0.1)
    terms, tr = dyn.update_with_rows(*sts[0], lay, 0.1)
    st = ctrl.stack.evaluate_stacked(0.1, k, tr)
    gains, pmask = lay.kernel_gains()
    parts = {
        "whole tick": lambda q, v: ctrl.compute(q, v, 0.1),
        "dynamics call + rows": lambda q, v: dyn.update_with_rows(q, v, lay, 0.1),
        "  its C++ part": lambda q, v: dyn._dyn.update_rows(q, v, refs),
        "  the references": lambda q, v: rows.references(0.1),
        "stacked terms": lambda q, v: ctrl.stack.evaluate_stacked(0.1, k, tr),
        "  the kernel's part": lambda q, v: k.stacked_terms(
            terms.Minv,
            terms.C,
            terms.tau_g,
            v,
            tr.JJ,
            tr.buf,
            lay.sizes,
            gains,
            pmask,
            TASK_INERTIA_EPS,
        ),  # fmt: skip
        "solve stage": lambda q, v: ctrl.solver.solve(st, terms, 0.1),
    }
    print(f"[stages] talos QP tick, compiled, each part alone, {n} calls each")
    pc = time.perf_counter
    for name, f in parts.items():
        ts = []
        for i in range(n):
            q, v = sts[i % len(sts)]
            t0 = pc()
            f(q, v)
            ts.append(pc() - t0)
        print(f"  {name:22s} {_stats(ts)}")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--n", type=int, default=10_000, help="ticks per variant (10,000)")
    p.add_argument("--loop-runs", type=int, default=3, help="closed-loop runs of each (3)")
    p.add_argument("--keep-env", action="store_true", help="keep OPENBLAS_CORETYPE/_L2_SIZE")
    p.add_argument(
        "--only", default="", help="comma list: fixed,limits,loop,blas,rows,stages (all)"
    )
    a = p.parse_args()
    if not a.keep_env:
        reexec_clean()
    header(sys.argv[1:])
    sections = {
        "fixed": lambda: fixed_base(a.n),
        "limits": lambda: joint_limits(a.n),
        "loop": lambda: closed_loop_joint_limits(a.loop_runs),
        "blas": lambda: blas_switch(a.n),
        "rows": lambda: compiled_rows(a.n),
        "stages": lambda: stages(a.n),
    }
    only = set(filter(None, a.only.split(",")))
    unknown = only - set(sections)
    if unknown:
        p.error(f"unknown sections {sorted(unknown)}; choose from {list(sections)}")
    for name, run in sections.items():
        if not only or name in only:
            run()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
