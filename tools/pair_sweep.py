"""Random pairs of reachable targets, nobody there (docs/design.md "From any reachable pose to any
reachable pose"): chains of moves, each move one pair, run in closed loop.

    python tools/pair_sweep.py [--pairs 200] [--per-chain 20] [--seed 0]

Chain k draws its targets with numpy's generator seeded ``seed + k`` (nudgebot.experiments.pairs).
Prints one JSON line per transition (flushed as it goes), then a summary line: the completion rate,
the share within the time bound, the times, stalls, self-started interactions, the peak tracking
error and the least confidence.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from nudgebot.experiments.pairs import run_chain, sample_targets, time_bound_s, where


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=200)
    parser.add_argument("--per-chain", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    results = []
    for k in range(math.ceil(args.pairs / args.per_chain)):
        count = min(args.per_chain, args.pairs - len(results))
        targets = sample_targets(np.random.default_rng(args.seed + k), count)
        for r in run_chain(targets, seed=args.seed + k):
            results.append(r)
            print(json.dumps({"chain": args.seed + k, "from": where(r.start), "to": where(r.target),
                              "start": r.start, "target": r.target, "distance_m": round(r.distance_m, 3),
                              "way_m": round(r.way_m, 3), "outcome": r.outcome, "duration_s": r.duration_s,
                              "bound_s": round(time_bound_s(r.way_m), 1), "vias": r.vias,
                              "peak_error_m_s": round(r.peak_error_m_s, 4),
                              "min_confidence": round(r.min_confidence, 3), "stalled": r.stalled,
                              "interactions": r.interactions}), flush=True)
    done = [r for r in results if r.outcome == "succeeded"]
    times = np.array([r.duration_s for r in done])
    speed = np.array([r.duration_s / r.way_m for r in done])
    classes = {}
    for r in results:
        key = f"{where(r.start)} -> {where(r.target)}"
        classes[key] = classes.get(key, 0) + 1
    print(json.dumps({
        "pairs": len(results), "completed": len(done), "completion_rate": round(len(done) / len(results), 4),
        "within_bound": sum(r.within_bound for r in results),
        "time_s": {"median": round(float(np.median(times)), 2), "p90": round(float(np.percentile(times, 90)), 2),
                   "max": round(float(times.max()), 2)},
        "s_per_m_of_way": {"median": round(float(np.median(speed)), 1), "max": round(float(speed.max()), 1)},
        "with_vias": sum(r.vias > 0 for r in results), "max_vias": max(r.vias for r in results),
        "stalls": sum(r.stalled for r in results), "interactions": sum(r.interactions for r in results),
        "peak_error_m_s": round(max(r.peak_error_m_s for r in results), 4),
        "min_confidence": round(min(r.min_confidence for r in results), 3),
        "classes": len(classes)}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
