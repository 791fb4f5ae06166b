"""The ``mptc`` command line: list scenarios and robots, run scenarios, compare controllers."""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

from mptc import __version__
from mptc.errors import MissingExtraError, MptcError, RunInterrupted
from mptc.extras import needs

#: the most characters of an error message printed (messages may echo input)
MAX_MESSAGE = 4000

SUMMARY_KEYS = (
    "diverged_at_s",
    "fell",
    "largest_survived_push_Ns",
    "max_com_error_m",
    "max_foot_slip_m",
    "contact_force_sum_over_weight",
    "qp_failures",
    "peak_contact_force_N",
    "final_contact_force_N",
    "energy_into_obstacles_J",
    "contact_transitions",
    "contact_stable",
    "peak_grab_force_N",
    "max_grab_displacement_m",
    "energy_into_person_J",
    "max_untouched_group_deviation_rad",
    "max_lyapunov_rate_between_events",
    "max_lyapunov_increase_between_events",
    "max_abs_commanded_lyapunov_rate_error",
    "lyapunov_final",
    "controller_tick_median_us",
    "realtime_factor",
)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="mptc",
        description="Modular Passive Tracking Control (MPTC): passivity-based whole-body torque "
        "control. Run a built-in scenario with `mptc run fixed-base-conflicting`; "
        "list them with `mptc list`.",
    )
    p.add_argument("--version", action="version", version=f"mptc {__version__}")
    p.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    sub.add_parser(
        "doctor",
        help="show versions, installed extras and whether the compiled kernel runs",
        description="Print the versions of mptc, Python and the core packages, which extras "
        "are installed (and the pip command for the missing ones), and whether the control "
        "tick runs the compiled kernel (and why not), with its build flags.",
    )

    sub.add_parser(
        "list",
        help="list built-in scenarios and robots",
        description="List the built-in scenarios and robot names.",
    )

    c = sub.add_parser(
        "check",
        help="validate a scenario file without running it",
        description="Validate a scenario file (keys, types, robot, frames, joints, gains) and "
        "build its controller and simulator, then judge the stability of the sampled closed "
        "loop (mptc.loop_stability): the loop (controller and simulator as `mptc run` steps "
        "them, no events) settles 0.3 s from the initial state and is linearised there by "
        "finite differences; an unstable mode is confirmed on the loop itself. A "
        "StabilityWarning line says when it is unstable. Per task, a design aid: the "
        "eigenvalues of that task's error dynamics alone (mptc.gains; ignores the coupling "
        "between tasks, contacts and the plant's joint terms), with a hint when its step is "
        "near or beyond the integrator's limit. Exit code 0 when it is usable (1 with "
        "--strict and a StabilityWarning), 2 with one message naming the file, the key and "
        "the fix otherwise.",
    )
    c.add_argument("scenario", help="built-in scenario name or path of a YAML file")
    c.add_argument(
        "--strict", action="store_true", help="exit with code 1 when a StabilityWarning is given"
    )
    c.add_argument(
        "--no-loop",
        action="store_true",
        help="skip the closed-loop estimate (it steps the controller and the simulator for "
        "0.3-1 s of simulated time): validation and the per-task estimate only",
    )
    c.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        dest="overrides",
        help="override a key before validation (as for `mptc run`)",
    )

    n = sub.add_parser(
        "new",
        help="write a commented starter scenario file",
        description="Write NAME.yaml, a commented starter scenario for a robot, to edit and run.",
        epilog="examples:\n  mptc new my_arm --robot panda && mptc run my_arm.yaml\n"
        "  mptc new my_dog --robot go2.urdf --base floating && mptc run my_dog.yaml",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    n.add_argument("name", help="scenario name; the file NAME.yaml is written")
    n.add_argument(
        "--robot",
        required=True,
        help="built-in robot (see `mptc list`) or path of a .urdf / MJCF .xml file",
    )
    n.add_argument(
        "--base",
        choices=["fixed", "floating"],
        default=None,
        help="a robot file's base: floating writes a standing scenario (feet, contacts and "
        "posture found from the file); default: what the file says (fixed for a URDF)",
    )
    n.add_argument("--force", action="store_true", help="overwrite an existing file")

    cmp_ = sub.add_parser(
        "compare",
        help="compare finished runs side by side",
        description="Print the metrics of several run folders (written by `mptc run`) side by "
        "side and write overlay plots (V and |Vdot_cmd_err|; CoM and foot errors when logged).",
        epilog="example:\n  mptc run talos-stand --controller mptc --out runs/a\n"
        "  mptc run talos-stand --controller id --out runs/b\n  mptc compare runs/a runs/b",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    cmp_.add_argument(
        "runs", nargs="+", metavar="RUN_DIR", help="folders holding metrics.json and log.npz"
    )
    cmp_.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="where to write comparison.png (default: the first run's parent)",
    )

    r = sub.add_parser(
        "run",
        help="run a scenario (built-in name or YAML file)",
        description="Simulate a scenario and write metrics.json, log.npz and PNG plots into "
        "--out. Several comma-separated controllers or weightings run one after the other, "
        "each into its own sub-folder, with a side-by-side table and comparison.png.",
        epilog="examples:\n  mptc run fixed-base-conflicting\n"
        "  mptc run fixed-base-conflicting --weighting pwow,identity\n"
        "  mptc run fixed-base-regulation --controller mptc,id,pdplus --out runs/reg\n"
        "  mptc run talos-stand --controller mptc,id --set simulator.plant.mass_scale=1.1\n"
        "  mptc run my_scenario.yaml",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    r.add_argument(
        "scenario", help="built-in scenario name (see `mptc list`) or path of a YAML file"
    )
    r.add_argument(
        "--controller",
        default=None,
        metavar="mptc|id|pdplus",
        help="control law for every task: mptc (eq. 17), id (eq. 52) or pdplus "
        "(FC-PTC, Sec. IV-B); comma-separated to compare; default: as in the file",
    )
    r.add_argument(
        "--weighting",
        default=None,
        metavar="pwow|identity|acceleration",
        help="stack weighting: pwow (eq. 41), identity (W = Psi), acceleration (ID-style); "
        "comma-separated to compare; default: as in the file",
    )
    r.add_argument(
        "--out", default=None, metavar="DIR", help="output folder (default: runs/<scenario>)"
    )
    r.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        dest="overrides",
        help="override a scenario key before validation, value in YAML, e.g. "
        "--set simulator.plant.mass_scale=1.1 --set simulator.ground.timeconst=0.02 "
        "(repeatable)",
    )
    r.add_argument(
        "--video",
        default=None,
        metavar="OUT.mp4",
        help="render the run offscreen into an MP4 (MuJoCo renderer; no GPU or display "
        "needed: EGL through Mesa, see the README)",
    )
    r.add_argument(
        "--record",
        default=None,
        metavar="OUT.rrd",
        help="write a rerun recording: the robot in 3-D, targets, CoM, DCM, contact forces and "
        "the Lyapunov curves on one timeline; open it with `rerun OUT.rrd` (or "
        '`rerun --web-viewer OUT.rrd` in a browser); needs pip install "mptc[view]"',
    )
    r.add_argument(
        "--view",
        action="store_true",
        help="show the run in MuJoCo's interactive viewer (needs a display)",
    )
    r.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    try:
        with needs("sweep"):
            from mptc.sweep.cli import add_parser as add_sweep
    except MissingExtraError as exc:  # lean install: `mptc sweep` then says what to install
        hint = f"not installed: pip install 'mptc[{exc.extra}]'"
        s = sub.add_parser("sweep", help=f"run a robustness campaign ({hint})")
        s.add_argument("rest", nargs=argparse.REMAINDER)
    else:
        add_sweep(sub)
    return p


def _split(value: str | None) -> list[str | None]:
    return [None] if value is None else [v.strip() for v in value.split(",") if v.strip()]


def _cmd_list() -> int:
    from mptc import robots
    from mptc.scenarios import loader

    print("scenarios:")
    for name in loader.builtin_names():
        sc, _ = loader.load(name)
        desc = " ".join(sc.description.split())
        print(f"  {name:28s} {desc[:90]}")
    print("robots:")
    for name, desc in robots.names().items():
        print(f"  {name:28s} {desc}")
    from mptc.sweep.campaign import builtin_campaigns

    print("campaigns (mptc sweep NAME):")
    for name, desc in builtin_campaigns().items():
        print(f"  {name:28s} {desc[:90]}")
    return 0


def _fmt(v: object) -> str:
    if isinstance(v, float):
        return f"{v:.3g}"
    return "-" if v is None else str(v)


def _cmd_check(args: argparse.Namespace) -> int:
    from mptc.gains import scenario_stability
    from mptc.loop_stability import (
        loop_stability,
        settle_time,
        single_support_stability,
        unstable_message,
    )
    from mptc.run.loop import check_log_size
    from mptc.scenarios import loader

    scenario, file = loader.load(args.scenario, args.overrides)
    built = loader.build(scenario, file)
    check_log_size(built)
    run = built.settings
    print(
        f"{file}: ok -- {run.name}: robot {run.robot_label} (nv {built.model.nv}), "
        f"{len(built.stack.entries)} tasks ({built.stack.dim} rows), "
        f"{len(built.schedule.events)} events, {len(built.contacts)} contacts, "
        f"{run.simulator} simulator, {run.duration:g} s"
    )
    report = scenario_stability(built)
    for r in report:
        if r.skipped is not None:
            print(f"  task {r.task}: {r.skipped}")
            continue
        ok = "ok" if r.warning is None else "hint: near or beyond the per-task limit"
        print(
            f"  task {r.task} (alone): fastest mode |lambda| {r.fastest:.4g} 1/s, |lambda| dt "
            f"{r.fastest * r.dt:.3g}; dt is {100 * r.step_fraction:.1f}% of the {r.integrator} "
            f"stability limit {r.limit_s:.3g} s: {ok}"
        )
    if args.no_loop:
        print("  closed loop: not estimated (--no-loop)")
        return 0
    loop = loop_stability(built, settle_time(built))
    print(f"  {loop.summary()}")
    hints = [r for r in report if r.warning is not None]
    verdicts = [("", loop, hints)]
    single = single_support_stability(built)  # a walk: its first step, one foot on the floor
    if single is not None:
        phase, ss = single
        where = f"in single support (stance {phase.stance}, swing {phase.swing})"
        print(f"  {where}: {ss.summary()}")
        swing = [r for r in scenario_stability(built, phase.swing_tasks) if r.warning]
        verdicts.append((f"{where}: ", ss, swing))
    unstable = [(where, v, causes) for where, v, causes in verdicts if v.unstable]
    for where, v, causes in unstable:
        print(f"StabilityWarning: {where}{unstable_message(v, causes)}")
    if not unstable and hints:
        names = ", ".join(repr(r.task) for r in hints)
        print(
            f"  note: the per-task estimate of {names} is near or beyond its limit, but the "
            "closed loop is stable (the coupling with the other tasks and the contacts damps it)"
        )
    return 1 if unstable and args.strict else 0


def _cmd_new(args: argparse.Namespace) -> int:
    from mptc import robots
    from mptc.starter import starter_scenario

    path = Path(f"{args.name}.yaml")
    if path.exists() and not args.force:
        print(f"mptc: error: {path} exists; use --force to overwrite it", file=sys.stderr)
        return 2
    # joints that move no mass are locked (the starter writes them as robot.lock_joints)
    robot = robots.load(args.robot, floating_base=args.base == "floating", lock_massless=True)
    if args.base is not None and robot.floating_base != (args.base == "floating"):
        have = "floating" if robot.floating_base else "fixed"
        print(
            f"mptc: error: --base {args.base}: {args.robot} has a {have} base; drop --base",
            file=sys.stderr,
        )
        return 2
    path.write_text(starter_scenario(args.name, args.robot, robot))
    print(f"wrote {path}; check it with `mptc check {path}` and run it with `mptc run {path}`")
    return 0


def _print_table(labels: list[str], metrics: list[dict]) -> None:
    width = max(12, *(len(x) for x in labels))
    print(f"{'metric':40s}" + "".join(f"{x:>{width + 2}s}" for x in labels))
    for key in SUMMARY_KEYS:
        if any(key in m for m in metrics):
            print(f"{key:40s}" + "".join(f"{_fmt(m.get(key)):>{width + 2}s}" for m in metrics))
    names = list(dict.fromkeys(n for m in metrics for n in m.get("final_task_errors", {})))
    for name in names:
        row = [m.get("final_task_errors", {}).get(name) for m in metrics]
        print(
            f"{'final_task_error.' + name:40s}" + "".join(f"{_fmt(x):>{width + 2}s}" for x in row)
        )


def _cmd_compare(args: argparse.Namespace) -> int:
    from mptc import plots
    from mptc.run.outputs import check_out_dir, read_run

    if args.out:
        check_out_dir(Path(args.out), "--out")  # before reading: a bad path fails first
    runs = []
    for d in map(Path, args.runs):
        m, log = read_run(d)  # refuses incomplete, damaged or interrupted runs
        runs.append((f"{d.name}: {m.get('controller')}/{m.get('weighting')}", m, log))
    _print_table([r[0] for r in runs], [r[1] for r in runs])
    out = Path(args.out) if args.out else Path(args.runs[0]).parent
    out.mkdir(parents=True, exist_ok=True)
    path = plots.plot_comparison(
        [(lab, log, {}) for lab, _, log in runs],
        out,
        title=" vs ".join(sorted({str(r[1].get("scenario")) for r in runs})),
    )
    print(f"wrote {path}")
    return 0


def comparison_label(scenario_name: str, controller: str | None, weighting: str | None) -> str:
    """The sub-folder (and video suffix) of one run of a comparison: the scenario's name and
    the values given on the command line, e.g. ``fixed-base-conflicting-pwow`` or
    ``my_arm-mptc-identity``. The name is the scenario's ``name`` key (a user file's too, not
    its file name) with every character but letters, digits, ``.``, ``_`` and ``-`` made ``_``
    (a name is never a path)."""
    safe = re.sub(r"[^A-Za-z0-9._-]", "_", scenario_name).strip(".") or "scenario"
    return "-".join([safe, *(x for x in (controller, weighting) if x is not None)])


def _cmd_run(args: argparse.Namespace) -> int:
    from mptc.run import run
    from mptc.scenarios import loader

    scenario, _ = loader.load(args.scenario, args.overrides)
    combos = [(c, w) for c in _split(args.controller) for w in _split(args.weighting)]
    base = Path(args.out) if args.out else Path("runs") / scenario.name
    results = []
    for c, w in combos:
        label = comparison_label(scenario.name, c, w)
        out = base if len(combos) == 1 else base / label
        video = args.video
        if video and len(combos) > 1:
            video = str(Path(video).with_name(f"{Path(video).stem}-{label}.mp4"))
        record = args.record
        if record and len(combos) > 1:
            record = str(Path(record).with_name(f"{Path(record).stem}-{label}.rrd"))
        res = run(
            args.scenario,
            c,
            w,
            out,
            progress=not args.quiet,
            plots=not args.no_plots,
            overrides=args.overrides,
            video=video,
            view=args.view,
            record=record,
        )
        for path in (video, record):
            if path:
                print(f"wrote {path}")
        results.append(res)
    labels = [f"{r.controller}/{r.weighting}" for r in results]
    print(f"\n{scenario.name}: {results[0].scenario.duration:g} s on {scenario.robot_label}")
    _print_table(labels, [r.metrics for r in results])
    if len(results) > 1:
        summary = {lab: r.metrics for lab, r in zip(labels, results, strict=True)}
        tmp = base / ".comparison.json.partial"
        tmp.write_text(json.dumps(summary, indent=2) + "\n")
        tmp.replace(base / "comparison.json")  # never a half-written file
        if not args.no_plots:
            from mptc import plots

            plots.plot_comparison(
                [(lab, r.log, {}) for lab, r in zip(labels, results, strict=True)],
                base,
                title=scenario.name,
            )
    for r in results:
        print(f"wrote {r.out_dir}")
    return 0


def _short_stability_warnings() -> None:
    """Print a StabilityWarning as one ``StabilityWarning: ...`` line (as `mptc check`
    does), not with the source line Python shows by default."""
    import warnings

    from mptc.gains import StabilityWarning

    if getattr(warnings.formatwarning, "mptc_short", False):
        return  # installed by an earlier main(): wrapping it again nests (RecursionError)
    default = warnings.formatwarning

    def fmt(
        message: Warning | str,
        category: type[Warning],
        filename: str,
        lineno: int,
        line: str | None = None,
    ) -> str:
        if issubclass(category, StabilityWarning):
            return f"StabilityWarning: {message}\n"
        return default(message, category, filename, lineno, line)

    fmt.mptc_short = True  # type: ignore[attr-defined]
    warnings.formatwarning = fmt


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``mptc`` command; returns the exit code (2 on bad input)."""
    from mptc.video import select_offscreen_gl

    select_offscreen_gl()  # before MuJoCo is imported: --video works without a display
    _short_stability_warnings()
    parser = _parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    try:
        if args.command == "doctor":
            from mptc.doctor import report

            print(report())
            return 0
        if args.command == "list":
            return _cmd_list()
        if args.command == "check":
            return _cmd_check(args)
        if args.command == "new":
            return _cmd_new(args)
        if args.command == "compare":
            return _cmd_compare(args)
        if args.command == "sweep":
            with needs("sweep"):
                from mptc.sweep.cli import command as sweep

            return sweep(args)
        from mptc.run.signals import terminate_as_interrupt

        with terminate_as_interrupt():  # `kill PID` keeps the simulated part, as Ctrl-C does
            return _cmd_run(args)
    except MptcError as exc:
        if args.debug:
            raise
        text = str(exc)
        if len(text) > MAX_MESSAGE:
            text = text[:MAX_MESSAGE] + f"... ({len(text)} characters)"
        print(f"mptc: error: {text}", file=sys.stderr)
        return 2
    except RunInterrupted as exc:
        where = f"; what was simulated is in {exc.out_dir} (metrics.json: interrupted: true)"
        print(f"mptc: interrupted{where if exc.out_dir else ''}", file=sys.stderr)
        return 130
    except KeyboardInterrupt:
        print("mptc: interrupted (no partial run was written)", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
