"""`nudgebot bench planner`: decision latency and accuracy of a planner backend.

    nudgebot bench planner [--backend local|openai] [--queries N] [--action-s S [--approach-seen-s S]]
                           [--method score|grammar] [--base-url URL] [--model NAME] [--json]

Prints one JSON object with ``--json`` (per-query records included), else a
short summary.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from nudgebot.errors import NudgebotError


def register_bench(bench_subparsers: Any) -> argparse.ArgumentParser:
    """Add ``planner`` to the ``nudgebot bench`` subcommands."""
    from nudgebot.planner.backends.local import METHODS

    parser = bench_subparsers.add_parser(
        "planner", help="latency and accuracy of a planner backend in a growing session",
        description="Run one growing planner session and report the first-query latency, "
                    "the median/max latency of later (appended) queries, and accuracy.")
    parser.add_argument("--backend", choices=("local", "openai"), default="local",
                        help="planner backend (default: local, the embedded SmolLM2)")
    parser.add_argument("--queries", type=int, default=6, metavar="N",
                        help="queries in the session (default: 6)")
    parser.add_argument("--action-s", type=float, default=0.0, metavar="S",
                        help="wall seconds the robot executes each action, while the planner prefetches "
                             "the next prompt (default: 0, queries back to back)")
    parser.add_argument("--approach-seen-s", type=float, default=None, metavar="S",
                        help="with --action-s: when, into the action, the person's next approach is seen and "
                             "the prompt prefetched again (default: half-way; >= --action-s: at the query)")
    parser.add_argument("--method", choices=METHODS, default=None,
                        help="local backend: likelihood scoring or grammar-constrained generation")
    parser.add_argument("--base-url", default=None, metavar="URL",
                        help="openai backend: an OpenAI-compatible server, e.g. http://127.0.0.1:8080/v1")
    parser.add_argument("--model", default=None, metavar="NAME",
                        help="openai backend: model name (default: gpt-4o)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(func=run)
    return parser


def run(args: argparse.Namespace) -> int:
    from nudgebot.experiments.bench_planner import bench_planner

    if args.queries < 1:
        raise NudgebotError(f"--queries must be >= 1; got {args.queries}")
    options: dict[str, Any] = {}
    if args.method is not None:
        if args.backend != "local":
            raise NudgebotError("--method applies to --backend local only")
        options["method"] = args.method
    if args.backend == "openai":
        if args.base_url:
            options["base_url"] = args.base_url
        if args.model:
            options["model"] = args.model
    elif args.base_url or args.model:
        raise NudgebotError("--base-url and --model apply to --backend openai only")
    result = bench_planner(args.backend, args.queries, options=options, action_s=args.action_s,
                           approach_seen_s=args.approach_seen_s)
    if args.json:
        print(json.dumps(result))
    else:
        print(f"backend {result['backend']} ({result['method'] or 'default'}), "
              f"{result['queries_run']} queries, ~{result['choices_per_query']} choices each")
        print(f"first query   {result['first_query_s']:.3f} s "
              f"({result['first_prompt_tokens']} prompt tokens)")
        if result["appended_median_s"] is not None:
            print(f"later queries median {result['appended_median_s']:.3f} s, "
                  f"max {result['appended_max_s']:.3f} s")
        print(f"accuracy      {result['accuracy']:.0%}")
    return 0
