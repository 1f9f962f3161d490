"""Generated dense kitchens, many seeds (docs/design.md "Dense layouts"): with nobody there, how many planned
actions complete and how many interactions the robot starts by itself; with a push toward a neighbour 10–15 cm
from the planned attractor, how often the push is corrected to that neighbour and the corrected action completes.

    python tools/dense_sweep.py [--seeds 50] [--first 0] [--jobs 2]

Seeds 0…N−1 of nudgebot.experiments.dense (the tests run a few of the same). Prints one JSON line per trial,
then the summary.
"""

from __future__ import annotations

import argparse
import json
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict

from nudgebot.experiments.dense import no_person_trial, push_trial


def _trial(job: tuple[str, int]) -> dict:
    kind, seed = job
    result = no_person_trial(seed) if kind == "no-person" else push_trial(seed)
    if result is None:
        return {"kind": kind, "seed": seed, "skipped": "no neighbour 10–15 cm away"}
    return {"kind": kind, **asdict(result)}


def summarize(rows: list[dict]) -> dict:
    quiet = [r for r in rows if r["kind"] == "no-person"]
    pushed = [r for r in rows if r["kind"] == "push" and "skipped" not in r]
    return {
        "no_person_layouts": len(quiet),
        "objects": [min(r["objects"] for r in quiet), max(r["objects"] for r in quiet)] if quiet else None,
        "planned_actions": sum(r["planned"] for r in quiet),
        "completed_actions": sum(r["completed"] for r in quiet),
        "completion_rate": round(sum(r["completed"] for r in quiet) / max(1, sum(r["planned"] for r in quiet)), 4),
        "layouts_all_completed": sum(r["completed"] == r["planned"] for r in quiet),
        "self_started_interactions": sum(r["interactions"] for r in quiet),
        "false_corrections": sum(len(r["corrections"]) for r in quiet),
        "stalls": sum(r["stalls"] for r in quiet),
        "push_layouts": len(pushed),
        "corrected_to_the_pushed_neighbour": sum([c[1] for c in r["corrections"]] == [f"move '{r['pushed_to']}'"]
                                                 for r in pushed),
        "correction_rate": round(sum([c[1] for c in r["corrections"]] == [f"move '{r['pushed_to']}'"]
                                     for r in pushed) / max(1, len(pushed)), 4),
        "corrected_action_completed": sum(bool(r["corrected_completed"]) for r in pushed),
    }


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=50)
    parser.add_argument("--first", type=int, default=0, help="first seed (to split a sweep over machines)")
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    jobs = [(kind, seed) for seed in range(args.first, args.first + args.seeds) for kind in ("no-person", "push")]
    rows = []
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        for row in pool.map(_trial, jobs):
            rows.append(row)
            print(json.dumps(row), flush=True)
    print(json.dumps(summarize(rows)), flush=True)
