"""The solve stage of the tick, ``ctrl.solver.solve(st, terms, t)``, timed inside
``Controller.compute`` (no profiler): build the problem, closed form or QP, the ladder's
glue. Prints p50 / p99 [us] of the solve stage and of the whole tick per setup.

Setups:

* ``qp``: the Talos balance QP tick of bench/bench_qp_tick.py (its ``build()``: 53 task
  rows, two SurfaceContacts, daqp) at near-standing states (q_scale 0.005, v_scale 0.05);
* ``fixed``: talos_left_leg of bench/bench_tick.py with the default PinvSolver (effort
  limits on: a QP on the ticks where eq. 36 would exceed them);
* ``fixed-free``: the same without torque limits (eq. 36 in closed form on every tick);
* ``stand``: the controller of the ``talos-stand`` scenario (``loader.build``: joint-limit
  rows on) at near-standing states (q_scale 0.005, v_scale 0.05, as ``qp``).

The solve is timed by a wrapper on the solver instance (``solver.solve``): ~0.1 us of its
own, the same for old and new. ``--old REF`` also loads the package at git ref ``REF`` as
``mptc_old`` (bench/old_vs_new.py's copy, kernel built from that ref) and alternates old and
new tick by tick on the same states (one process: the ratio new/old is fair on this busy
2-core machine); it checks both command the same torques. The old compiled model stage
(``_dynamics``) cannot load beside the new one: run with ``MPTC_DYNAMICS=0`` for a fair
whole-tick ratio (the solve-stage ratio does not depend on it). ``--breakdown`` times the
parts of the new solve stage (each wrapped with a timer, ~0.15 us each; nested parts
include their children).

    python bench/solve_glue.py                            # new only, 3 setups
    MPTC_DYNAMICS=0 python bench/solve_glue.py --old main --rounds 5
    python bench/solve_glue.py --breakdown --setups qp
"""

from __future__ import annotations

import argparse
import importlib
import time
from types import ModuleType

import numpy as np
from _timing import calibration_ms, reexec_clean

SOLE = (0.18, 0.11)
SETUPS = ("qp", "fixed", "fixed-free", "stand")


def qp_setup(pkg: ModuleType):
    """(model, controller, states) of bench_qp_tick.build() with ``pkg`` (mptc or mptc_old)."""
    import pinocchio as pin

    name = pkg.__name__
    robots = importlib.import_module(f"{name}.robots")
    contacts = importlib.import_module(f"{name}.contacts")
    tasks = importlib.import_module(f"{name}.tasks")
    QPController = importlib.import_module(f"{name}.controller").QPController
    model = robots.load("talos")
    s = pkg.TaskStack(model)
    s.add(tasks.CoMTask(model), pkg.MPTCLaw(3000, 1000), 10.0)
    s.add(tasks.AngularMomentumTask(model), pkg.IDLaw(1, 5, kp=1, kd=5), 0.1)
    s.add(
        pkg.CartesianTask(model, "torso_2_link", axes=["rx", "ry", "rz"], name="torso"),
        pkg.MPTCLaw(300, 40),
    )
    s.add(pkg.PostureTask(model), pkg.MPTCLaw(50, 5), 0.1)
    for side in ("left", "right"):
        s.add(
            pkg.CartesianTask(model, f"{side}_sole_link", name=f"{side}_foot"),
            pkg.MPTCLaw([3000] * 3 + [300] * 3, [300] * 3 + [30] * 3),
            100.0,
        )
    cs = [
        contacts.SurfaceContact(model, f"{side}_sole_link", *SOLE, name=f"{side}_sole")
        for side in ("left", "right")
    ]
    rng = np.random.default_rng(7)
    sts = []
    for _ in range(50):
        q = pin.integrate(model.model, model.q_reference, 0.005 * rng.standard_normal(model.nv))
        sts.append((q, 0.05 * rng.standard_normal(model.nv)))
    return model, QPController(s, cs), sts


def fixed_setup(pkg: ModuleType, limits: bool = True):
    """(model, controller, states) of bench_tick.build("talos_left_leg", limits)."""
    robots = importlib.import_module(f"{pkg.__name__}.robots")
    PinvSolver = importlib.import_module(f"{pkg.__name__}.solvers").PinvSolver
    model = robots.load("talos_left_leg")
    joints = model.joint_names
    stack = pkg.TaskStack(model, "pwow")
    law = pkg.MPTCLaw
    stack.add(pkg.JointTask(model, joints[:3], name="A"), law(300, [40, 20, 10]))
    stack.add(pkg.JointTask(model, joints[3:], name="B"), law(40, 2))
    stack.add(
        pkg.CartesianTask(model, "left_sole_link", name="foot"),
        law([2000] * 3 + [100] * 3, [500] * 3 + [20] * 3),
    )
    solver = PinvSolver(model, torque_limits=None if limits else False)
    rng = np.random.default_rng(7)
    sts = [
        (model.q_reference + 0.3 * rng.standard_normal(model.nq), rng.standard_normal(model.nv))
        for _ in range(50)
    ]
    return model, pkg.Controller(stack, solver), sts


def stand_setup(pkg: ModuleType):
    """(model, controller, states) of the talos-stand scenario's controller."""
    import pinocchio as pin

    loader = importlib.import_module(f"{pkg.__name__}.scenarios.loader")
    sc, f = loader.load("talos-stand", [])
    built = loader.build(sc, f, "mptc")
    m = built.model
    rng = np.random.default_rng(7)
    sts = []
    for _ in range(50):
        q = pin.integrate(m.model, m.q_reference, 0.005 * rng.standard_normal(m.nv))
        sts.append((q, 0.05 * rng.standard_normal(m.nv)))
    return m, built.controller, sts


def setup(pkg: ModuleType, name: str):
    if name == "qp":
        return qp_setup(pkg)
    if name == "stand":
        return stand_setup(pkg)
    return fixed_setup(pkg, limits=name == "fixed")


class SolveTimer:
    """Times ``ctrl.solver.solve`` (an instance attribute shadowing the method) into a list."""

    def __init__(self, ctrl) -> None:
        solver = ctrl.solver
        real = solver.solve
        self.samples: list[float] = []
        out, pc = self.samples, time.perf_counter

        def timed(st, terms, t):
            t0 = pc()
            r = real(st, terms, t)
            out.append(pc() - t0)
            return r

        solver.solve = timed


def counters(ctrl) -> str:
    s = ctrl.solver
    return (
        f"limited {getattr(s, 'limited_ticks', '-')} failures {getattr(s, 'failures', '-')} "
        f"recoveries {getattr(s, 'recoveries', '-')}"
    )


def run(ctrls, sts, n: int, warmup: int) -> tuple[list[np.ndarray], list[np.ndarray], float]:
    """Alternate the controllers tick by tick (which goes first alternates too): per
    controller the solve-stage and tick times [us], and the largest torque difference."""
    k = len(sts)
    for i in range(warmup):
        q, v = sts[i % k]
        for c in ctrls:
            c.compute(q, v, 1e-3 * i)
    timers = [SolveTimer(c) for c in ctrls]
    ticks = [np.empty(n) for _ in ctrls]
    diff = 0.0
    pc = time.perf_counter
    order = list(range(len(ctrls)))
    for i in range(n):
        q, v = sts[i % k]
        t = 1e-3 * (warmup + i)
        taus = {}
        for j in order if i % 2 == 0 else order[::-1]:
            t0 = pc()
            r = ctrls[j].compute(q, v, t)
            ticks[j][i] = pc() - t0
            taus[j] = r.tau
        if len(ctrls) > 1:
            diff = max(diff, float(np.max(np.abs(taus[0] - taus[1]))))
    solves = [np.asarray(tm.samples) * 1e6 for tm in timers]
    return solves, [x * 1e6 for x in ticks], diff


def _fmt(x: np.ndarray) -> str:
    return f"p50 {np.median(x):6.1f}  p99 {np.percentile(x, 99):6.1f}  max {x.max():7.1f}"


#: what --breakdown times: (where, attribute, label); where is "solver", "weighting" or a
#: module of mptc (its function, looked up where the caller finds it)
PARTS = [
    ("solver", "solve", "solve (the stage)"),
    ("solver", "build", "  build"),
    ("solver", "actuation", "    actuation (U's L)"),
    ("weighting", "qp_cost", "    weighting.qp_cost"),
    ("mptc.solvers.qp", "regularise", "    regularise (QP)"),
    ("mptc.solvers.pinv", "regularise", "    regularise (pinv)"),
    ("solver", "_contact_rows", "    contact rows"),
    ("solver", "solve_problem", "  solve_problem"),
    ("mptc.solvers.ladder", "closed_form", "    closed_form"),
    ("mptc.formulation", "unconstrained_minimiser", "      unconstrained_minimiser"),
    ("mptc.formulation", "violates", "      violates"),
    ("solver", "joint_limit_excess", "    joint_limit_excess"),
    ("solver", "add_joint_limit_rows", "    add_joint_limit_rows"),
    ("solver", "_solve_with", "    _solve_with"),
    ("solver", "_daqp_solve", "      daqp.solve"),
    ("mptc.solvers.ladder", "_proxqp_bounded", "      proxqp"),
    ("solver", "_accept", "    _accept"),
    ("mptc.solvers.ladder", "_interior", "      _interior"),
    ("solver", "_solution", "      _solution"),
]


def breakdown(name: str, n: int, warmup: int) -> None:
    """Per-call p50 of the parts of the new solve stage (each part wrapped with a timer)."""
    import mptc

    _, ctrl, sts = setup(mptc, name)
    samples: dict[str, list[float]] = {}
    pc = time.perf_counter
    missing, wrapped = [], []
    where = {"solver": ctrl.solver, "weighting": ctrl.stack.weighting_object}
    for owner, attr, label in PARTS:
        obj = where.get(owner) or importlib.import_module(owner)
        fn = getattr(obj, attr, None)
        if fn is None:  # renamed: that line of the table would be missing
            missing.append(f"{owner}.{attr}")
            continue
        out = samples.setdefault(label, [])

        def timed(*a, _fn=fn, _out=out, **kw):
            t0 = pc()
            r = _fn(*a, **kw)
            _out.append(pc() - t0)
            return r

        wrapped.append((obj, attr, fn))
        setattr(obj, attr, timed)
    k = len(sts)
    try:
        for i in range(warmup + n):
            if i == warmup:
                for v in samples.values():
                    v.clear()
            q, v = sts[i % k]
            ctrl.compute(q, v, 1e-3 * i)
    finally:  # the modules' functions back (the next setup wraps them afresh)
        for obj, attr, fn in wrapped:
            setattr(obj, attr, fn)
    print(f"[{name}] breakdown over {n} ticks ({counters(ctrl)}): per call p50 [us], calls/tick")
    for label, xs in samples.items():
        if xs:
            a = np.asarray(xs) * 1e6
            print(f"  {label:34s} {np.median(a):7.2f}  x{len(xs) / n:4.2f}")
    if missing:
        print(f"  not in this setup: {', '.join(missing)}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--setups", default=",".join(SETUPS), help=f"of {','.join(SETUPS)}")
    ap.add_argument("--n", type=int, default=4000, help="timed ticks per round (4000)")
    ap.add_argument("--rounds", type=int, default=3, help="rounds (3)")
    ap.add_argument("--warmup", type=int, default=300)
    ap.add_argument("--old", help="git ref to compare against in this process (old_vs_new)")
    ap.add_argument("--breakdown", action="store_true", help="time the parts of the stage")
    ap.add_argument("--keep-env", action="store_true", help="keep OPENBLAS_CORETYPE/_L2_SIZE")
    a = ap.parse_args(argv)
    reexec_clean(a.keep_env)
    names = [x for x in a.setups.split(",") if x]
    if any(x not in SETUPS for x in names):
        ap.error(f"setups must be of {SETUPS}")
    if a.breakdown:
        for name in names:
            breakdown(name, a.n, a.warmup)
        return 0
    pkgs: list[ModuleType] = []
    if a.old:
        import old_vs_new as ovn

        root, sha = ovn.materialise(a.old)
        import mptc as new

        ovn.import_all(new)
        pkgs = [ovn.import_old(root), new]
        print(f"old: {a.old} = {sha[:10]} ({ovn.kernel_status(pkgs[0])}); new: {new.__file__}")
    else:
        import mptc as new

        pkgs = [new]
    print(f"calibration loop: {calibration_ms():.2f} ms")
    for name in names:
        built = [setup(p, name) for p in pkgs]
        ctrls = [b[1] for b in built]
        rounds: list[list[np.ndarray]] = [[] for _ in pkgs]
        tick_all: list[list[np.ndarray]] = [[] for _ in pkgs]
        worst = 0.0
        for r in range(a.rounds):
            solves, ticks, diff = run(ctrls, built[0][2], a.n, a.warmup if r == 0 else 0)
            worst = max(worst, diff)
            for j in range(len(pkgs)):
                rounds[j].append(solves[j])
                tick_all[j].append(ticks[j])
        print(f"[{name}] {a.rounds} x {a.n} ticks")
        labels = ["old", "new"] if a.old else ["new"]
        for j, lab in enumerate(labels):
            sv, tk = np.concatenate(rounds[j]), np.concatenate(tick_all[j])
            print(f"  {lab}: solve {_fmt(sv)}   tick {_fmt(tk)}   {counters(ctrls[j])}")
        if a.old:
            per = [np.median(n) / np.median(o) for o, n in zip(*rounds, strict=True)]
            so, sn = np.concatenate(rounds[0]), np.concatenate(rounds[1])
            to, tn = np.concatenate(tick_all[0]), np.concatenate(tick_all[1])
            print(
                f"  new/old: solve p50 {np.median(sn) / np.median(so):.3f} (rounds "
                f"{min(per):.3f}-{max(per):.3f}), p99 "
                f"{np.percentile(sn, 99) / np.percentile(so, 99):.3f}; tick p50 "
                f"{np.median(tn) / np.median(to):.3f}; max |tau_new - tau_old| {worst:.1e}"
            )
    print(f"calibration loop: {calibration_ms():.2f} ms (at the end)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
