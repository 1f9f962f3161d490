"""`nudgebot bench belief | sim | planner`: benchmarks, each printing one JSON object with --json."""

from __future__ import annotations

import argparse
import importlib
import json
import sys

# Further benchmarks register under `bench` through a module-level `register_bench(bench_subparsers)`.
BENCH_MODULES = ("nudgebot.commands.bench_planner",)


def _print(result: dict, as_json: bool) -> int:
    if as_json:
        print(json.dumps(result))
    else:
        width = max(map(len, result))
        for key, value in result.items():
            print(f"{key:<{width}}  {value}")
    return 0


def _belief(args: argparse.Namespace) -> int:
    from nudgebot.experiments.bench_belief import bench_belief

    if not args.json:
        print(f"timing belief updates at {args.particles} particles (nudgebot, pfilter) …", file=sys.stderr)
    return _print(bench_belief(args.particles, seconds=args.seconds, seed=args.seed), args.json)


def _sim(args: argparse.Namespace) -> int:
    from nudgebot.experiments.bench_sim import bench_sim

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
    for module_name in BENCH_MODULES:
        importlib.import_module(module_name).register_bench(bench_sub)
