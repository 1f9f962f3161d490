"""Sweep throughput (docs/sweep.md): the same cases on local Ray workers and in a plain serial loop, in one run.

    python tools/sweep_throughput.py [--pushes 14] [--bumps 6] [--workers 2] [--out DIR]

Runs the serial loop first, then Ray (a new local instance, started and shut down inside the timed run),
and prints one JSON object: cases per minute of each, their ratio, Ray's start-up time, and the worker time
per case not spent in cases (scheduling, transfers, idle workers at the end) with and without start-up.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

from nudgebot.experiments.sweep.engine import EngineConfig
from nudgebot.experiments.sweep.run import push_bump_ids, run_sweep


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pushes", type=int, default=14)
    parser.add_argument("--bumps", type=int, default=6)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default=None, help="folder for both runs' results (default: a temporary one)")
    args = parser.parse_args()
    out = Path(args.out or tempfile.mkdtemp(prefix="sweep-throughput-"))
    cases = push_bump_ids(args.pushes, args.bumps)
    serial, serial_rows = run_sweep(args.seed, cases, out / "serial", EngineConfig(serial=True))
    ray, ray_rows = run_sweep(args.seed, cases, out / "ray", EngineConfig(workers=args.workers))
    same = ({r["case"]: r["outcome"] for r in serial_rows} == {r["case"]: r["outcome"] for r in ray_rows})
    n = len(cases)
    ray_per_min = 60.0 * n / ray["wall_time_s"]  # start-up included: what a user waits for
    serial_per_min = 60.0 * n / serial["wall_time_s"]
    print(json.dumps({
        "cases": n, "workers": args.workers,
        "serial_wall_s": serial["wall_time_s"], "serial_cases_per_min": round(serial_per_min, 2),
        "ray_wall_s": ray["wall_time_s"], "ray_cases_per_min": round(ray_per_min, 2),
        "ratio": round(ray_per_min / serial_per_min, 3),
        "ray_startup_s": ray["startup_s"],
        "ratio_without_startup": round(serial["wall_time_s"] / (ray["wall_time_s"] - ray["startup_s"]), 3),
        "serial_case_s": round(serial["case_time_s"] / n, 3), "ray_case_s": round(ray["case_time_s"] / n, 3),
        "ray_overhead_per_case_s": ray["overhead_per_case_s"],
        "ray_overhead_per_case_with_startup_s": round(
            (args.workers * ray["wall_time_s"] - ray["case_time_s"]) / n, 3),
        "serial_overhead_per_case_s": serial["overhead_per_case_s"],
        "same_outcomes": same, "out": str(out)}))


if __name__ == "__main__":
    main()
