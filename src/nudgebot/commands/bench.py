"""`nudgebot bench belief | sim | planner`: the benchmarks of :mod:`nudgebot.bench`, each printing one JSON
object with --json."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from nudgebot.errors import NudgebotError


def _print(result: dict, as_json: bool) -> int:
    if as_json:
        print(json.dumps(result))
    else:
        width = max(map(len, result))
        for key, value in result.items():
            print(f"{key:<{width}}  {value}")
    return 0


def _belief(args: argparse.Namespace) -> int:
    from nudgebot.bench.belief import bench_belief

    if not args.json:
        print(f"timing belief updates at {args.particles} particles (nudgebot, pfilter) …", file=sys.stderr)
    return _print(bench_belief(args.particles, seconds=args.seconds, seed=args.seed), args.json)


def _sim(args: argparse.Namespace) -> int:
    from nudgebot.bench.sim import bench_sim

    if not args.json:
        print(f"running the closed loop for {args.seconds} s of sim time …", file=sys.stderr)
    result = bench_sim(args.seconds, particles=args.particles, belief_hz=args.belief_hz, seed=args.seed,
                       belief_worker=not args.in_process)
    note = wait_note(result)
    if note:  # on stderr: the JSON stays one object
        print(note, file=sys.stderr)
    return _print(result, args.json)


def wait_note(result: dict) -> str | None:
    """A line for a ``bench sim`` result whose wall time went largely (over 10 %) to waiting for the
    belief worker, else None."""
    if result["belief_wait_s"] <= 0.1 * result["wall_time_s"]:
        return None
    return (f"note: the loop spent {result['belief_wait_s']:.3f} s of its {result['wall_time_s']:.3f} s waiting for "
            "the belief worker, which the machine paused; cpu_real_time_factor is the steadier figure")


def register(subparsers) -> None:
    bench = subparsers.add_parser("bench", help="benchmarks (belief update, closed loop, planner)")
    bench_sub = bench.add_subparsers(dest="bench", metavar="WHAT", required=True)
    belief = bench_sub.add_parser("belief", help="belief update rate, nudgebot vs pfilter (whole-array callbacks)")
    belief.add_argument("--particles", type=int, default=1000)
    belief.add_argument("--seconds", type=float, default=1.0, help="minimum timing per filter (s)")
    belief.add_argument("--seed", type=int, default=0)
    belief.add_argument("--json", action="store_true", help="print one JSON object")
    belief.set_defaults(func=_belief)
    sim = bench_sub.add_parser("sim", help="closed-loop real-time factor (1 kHz control)")
    sim.add_argument("--seconds", type=float, default=10.0, help="sim time to run (s)")
    sim.add_argument("--particles", type=int, default=300)
    sim.add_argument("--belief-hz", type=float, default=100.0)
    sim.add_argument("--in-process", action="store_true",
                     help="run the belief filter inside the control loop instead of in a worker process")
    sim.add_argument("--seed", type=int, default=0)
    sim.add_argument("--json", action="store_true", help="print one JSON object")
    sim.set_defaults(func=_sim)
    _register_planner(bench_sub)


def _register_planner(bench_subparsers: Any) -> None:
    """``nudgebot bench planner [--backend local|openai] [--queries N] [--action-s S [--approach-seen-s S]]
    [--method score|grammar] [--base-url URL] [--model NAME] [--json]``."""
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
    parser.set_defaults(func=_planner)


def _planner(args: argparse.Namespace) -> int:
    from nudgebot.bench.planner import bench_planner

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
