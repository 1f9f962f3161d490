"""`nudgebot sweep --pushes N --bumps M --out DIR`: randomized pushes and bumps, each a closed-loop episode, on Ray."""

from __future__ import annotations

import json
import sys
from pathlib import Path


def _one_line_error(prog: str):
    """An argparse ``error`` that prints one line (no usage) and exits with 2, as NudgebotError does."""
    def error(message: str):
        print(f"nudgebot: error: {prog}: {message}", file=sys.stderr)
        raise SystemExit(2)
    return error


def _refuse_extras(parser):
    """Unknown arguments refused by this command's parser, in its one line (the top-level parser would
    print its usage too)."""
    parse_known_args = parser.parse_known_args

    def parse(args=None, namespace=None):
        namespace, extras = parse_known_args(args, namespace)
        if extras:
            parser.error(f"unrecognized arguments: {' '.join(extras)}")
        return namespace, extras
    return parse


def _print_summary(summary: dict, out: str) -> None:
    rate = summary["success_rate"]
    print(f"pushes: {summary['corrected']}/{summary['pushes']} corrected"
          f"{'' if rate is None else f' ({100 * rate:.1f} %)'}; wrong target {summary['wrong_target']}, "
          f"missed {summary['missed']}, incomplete {summary['incomplete']}")
    print(f"bumps: {summary['bumps']}, false corrections {summary['false_corrections']}, "
          f"incomplete {summary['bumps_incomplete']}; errors {summary['errors']}")
    for name in ("mass_latency_s", "commit_latency_s"):
        figures = summary[name]
        print(f"{name}: p50 {figures['p50']}  p90 {figures['p90']}  p95 {figures['p95']}  max {figures['max']}")
    if summary["failing"]:
        print(f"failing: {' '.join(summary['failing'])}")
    print(f"{summary['cases_done']}/{summary['cases_total']} cases in {summary['wall_time_s']:.1f} s on "
          f"{summary['engine']} ({summary['workers']} workers, {summary['cases_per_min']} cases/min) → {out}")


def _sweep(args) -> int:
    from nudgebot.errors import NudgebotError
    from nudgebot.experiments.sweep.cases import parse_case_id
    from nudgebot.experiments.sweep.engine import EngineConfig
    from nudgebot.experiments.sweep.report import write_report
    from nudgebot.experiments.sweep.run import push_bump_ids, run_sweep

    for name in ("pushes", "bumps", "seed"):
        if getattr(args, name) < 0:
            raise NudgebotError(f"--{name}: expected an integer >= 0, got {getattr(args, name)}")
    if args.case:
        if args.pushes or args.bumps or args.address is not None:
            raise NudgebotError("--case reruns the named cases in this process: expected no --pushes, --bumps "
                                "or --address with it")
        for text in args.case:
            parse_case_id(text)
        case_ids, serial = list(dict.fromkeys(args.case)), True
    else:
        if args.pushes + args.bumps == 0:
            raise NudgebotError("expected --pushes N or --bumps M (at least one case), or --case ID")
        case_ids, serial = push_bump_ids(args.pushes, args.bumps), args.serial
    config = EngineConfig(serial=serial, workers=args.workers, address=args.address)
    from nudgebot.experiments.sweep.episode import EPISODES

    summary, rows = run_sweep(args.seed, case_ids, args.out, config, episode=EPISODES[args.force_estimate])
    summary["force_estimate"] = args.force_estimate
    (Path(args.out) / "summary.json").write_text(json.dumps(summary, indent=2))
    write_report(summary, rows, args.out)
    if args.json:
        print(json.dumps(summary))
    else:
        _print_summary(summary, args.out)
    return 130 if summary["interrupted"] else 0


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "sweep", help="randomized pushes and bumps, each a closed-loop episode, in parallel on Ray",
        description="Generate push and bump cases from a seed and run each as a headless episode of the "
                    "simulated iiwa (scripted planner), on a local Ray instance or an existing cluster.")
    parser.error = _one_line_error("sweep")
    parser.parse_known_args = _refuse_extras(parser)
    parser.add_argument("--pushes", type=int, default=0, metavar="N", help="push cases push-0 … push-(N-1)")
    parser.add_argument("--bumps", type=int, default=0, metavar="M", help="bump cases bump-0 … bump-(M-1)")
    parser.add_argument("--seed", type=int, default=0, metavar="S", help="the sweep's seed (default 0)")
    parser.add_argument("--case", action="append", metavar="ID",
                        help="rerun only this case (e.g. push-12) of the sweep with --seed, in this process; "
                             "repeatable")
    parser.add_argument("--address", default=None, metavar="ADDR",
                        help="an existing Ray cluster (auto, HOST:PORT, ray://HOST:PORT); default: a new local one")
    parser.add_argument("--workers", type=int, default=None, metavar="W",
                        help="local Ray's CPUs, one case each (default: this machine's cores); with --address, "
                             "cases kept running (default: the cluster's CPUs)")
    parser.add_argument("--serial", action="store_true", help="run the cases one after the other in this "
                                                               "process, without Ray (for comparison)")
    parser.add_argument("--out", required=True, metavar="DIR",
                        help="folder for results.jsonl, summary.json, report.md and figures")
    parser.add_argument("--force-estimate", choices=["observer", "exact"], default="observer",
                        help="the simulated arm's external-force estimate: a momentum observer less its friction "
                             "band, as a real arm's (default), or the applied wrench itself (the idealised check)")
    parser.add_argument("--json", action="store_true", help="print the summary as one JSON object, last on stdout")
    parser.set_defaults(func=_sweep)
