"""The ``mptc sweep`` subcommand (registered by :mod:`mptc.cli`)."""

from __future__ import annotations

import argparse
import json


def add_parser(sub: argparse._SubParsersAction) -> None:
    s = sub.add_parser(
        "sweep",
        help="run a robustness campaign (many perturbed trials, several controllers)",
        description="Run the trials of a campaign file (base scenario, controller variants, "
        "perturbation distributions, trials per variant, seed) in parallel; finished trials "
        "are kept, so an interrupted campaign resumes with the same command (refused when the "
        "campaign, its scenario or the mptc build changed: fingerprint.json). Everything is "
        "checked before the first trial. Writes trials/<id>.json, results.parquet (one row per "
        "trial, with its fingerprint), report.md (survival with 95 % "
        "Wilson intervals per controller and perturbation level), survival.png, errors.png. "
        "The campaign format is in docs/sweep.md.",
        epilog="examples:\n  mptc sweep robustness-stand --workers 2\n"
        "  mptc sweep report runs/sweep-robustness-stand   # re-make the report from the rows\n"
        "  mptc sweep robustness-stand --limit 20      # 20 more trials, then the report\n"
        "  mptc sweep robustness-stand --replay mptc-00007\n"
        "  mptc sweep gains model-errors-talos-walk-all   # MPTC's K, D and the matched ID gains\n"
        "  mptc sweep gains robustness-walk --variant id-matched\n"
        "  mptc sweep tune model-errors-go2-stand-all --workers 2   # the tuned-gains arm\n"
        "  mptc sweep my_campaign.yaml --scheduler tcp://10.0.0.5:8786",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    s.add_argument(
        "campaign",
        help="built-in campaign name or path of a campaign YAML file; or `report` followed by "
        "a campaign folder: re-make its report.md and plots from its stored rows; or `gains` "
        "followed by a campaign: print each variant's task gains at the initial state and check "
        "that the ID gains match MPTC's impedance (exit 2 if not); or `tune` followed by a "
        "campaign: tune every variant's gain scale by the same procedure on the nominal plant "
        "and write the tuned campaign (docs/sweep.md)",
    )
    s.add_argument("dir", nargs="?", default=None, help=argparse.SUPPRESS)
    s.add_argument("--out", default=None, metavar="DIR", help="default: runs/sweep-<name>")
    s.add_argument("--workers", type=int, default=None, help="local processes (default: all cores)")
    s.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run on a Dask distributed cluster (tcp://host:port) instead of local processes",
    )
    s.add_argument("--limit", type=int, default=None, help="at most this many new trials now")
    s.add_argument(
        "--replay",
        default=None,
        metavar="ID",
        help="rerun one trial (e.g. mptc-00007) and compare it with its stored row",
    )
    s.add_argument(
        "--trial-timeout",
        type=float,
        default=None,
        metavar="S",
        help="a trial running longer is an error row and the campaign goes on (default 600 s)",
    )
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.add_argument(
        "--scales",
        default=None,
        metavar="S,S,...",
        help="with `tune`: the candidate gain scales (K x s, D x sqrt(s)); default 0.25,0.5,1,2,4",
    )
    s.add_argument(
        "--tuning-trials",
        type=int,
        default=None,
        metavar="N",
        help="with `tune`: tuning trials per candidate (default 4)",
    )
    s.add_argument(
        "--variant",
        action="append",
        default=None,
        metavar="NAME",
        help="with `gains`: check only this variant (repeatable; default: every variant)",
    )


def command(args: argparse.Namespace) -> int:
    from mptc.errors import ConfigurationError
    from mptc.sweep import TRIAL_TIMEOUT_S, replay, report_dir, run_campaign

    if args.campaign == "report":
        if args.dir is None:
            raise ConfigurationError("give the campaign folder: mptc sweep report DIR")
        path = report_dir(args.dir)
        print(f"report re-made from the stored rows: {path}")
        return 0
    if args.campaign == "gains":
        return _gains(args.dir, args.variant)
    if args.campaign == "tune":
        return _tune(args)
    if args.dir is not None:
        raise ConfigurationError(
            f"unexpected argument {args.dir!r}: mptc sweep CAMPAIGN [options], or mptc sweep "
            "report DIR"
        )
    if args.replay:
        r = replay(args.campaign, args.replay, args.out)
        print(json.dumps(r["row"], indent=1, sort_keys=True, default=str))
        if r["identical"] is None:
            print(f"no stored row of {args.replay} to compare with")
            return 0
        if r["identical"]:
            print(f"{args.replay}: identical to the stored row")
            return 0
        for k, (a, b) in r["differences"].items():
            print(f"  {k}: stored {a!r}, now {b!r}")
        return 1
    timeout = TRIAL_TIMEOUT_S if args.trial_timeout is None else args.trial_timeout
    out, ran = run_campaign(
        args.campaign, args.out, args.workers, args.scheduler, args.limit, not args.quiet, timeout
    )
    print(f"{ran} trials run now; results in {out}/results.parquet, report {out}/report.md")
    return 0


def _gains(campaign: str | None, variants: list[str] | None) -> int:
    """``mptc sweep gains CAMPAIGN [--variant NAME ...]``: the gain table, then the matching
    check."""
    from mptc.errors import ConfigurationError
    from mptc.sweep.campaign import load_campaign
    from mptc.sweep.gains import format_table, gain_table, pick_variants, verify

    if campaign is None:
        raise ConfigurationError("give the campaign: mptc sweep gains CAMPAIGN")
    lc = load_campaign(campaign)
    rows = [g for v in pick_variants(lc, variants) for g in gain_table(lc, v)]
    print(f"{lc.name}: gains of trial 0 at the initial state (diagonals)\n")
    print(format_table(rows))
    verify(lc.name, rows)
    print("\nevery ID law is matched to MPTC's impedance (kp = Lambda^-1 K, kd = Lambda^-1 D)")
    return 0


def _tune(args: argparse.Namespace) -> int:
    """``mptc sweep tune CAMPAIGN``: every variant's gain scale by the same procedure."""
    from mptc.errors import ConfigurationError
    from mptc.sweep.tune import SCALES, TUNING_TRIALS, format_result, tune

    if args.dir is None:
        raise ConfigurationError("give the campaign: mptc sweep tune CAMPAIGN")
    scales: tuple[float, ...] = SCALES
    if args.scales is not None:
        try:
            scales = tuple(float(x) for x in args.scales.split(","))
        except ValueError:
            raise ConfigurationError(
                f"--scales is a comma-separated list of numbers > 0, got {args.scales!r}"
            ) from None
    trials = TUNING_TRIALS if args.tuning_trials is None else args.tuning_trials
    result = tune(args.dir, args.out, scales, trials, args.workers, not args.quiet)
    print(format_result(result))
    print(f"\ntuned campaign: {result['tuned']} (run it with mptc sweep {result['tuned']})")
    return 0
