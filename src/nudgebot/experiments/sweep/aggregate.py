"""A sweep's figures from its rows: counts per outcome, success rate, latency percentiles, throughput."""

from __future__ import annotations

import numpy as np

PERCENTILES = (50, 90, 95, 99)


def percentiles(values: list[float]) -> dict:
    """p50 … p99 and max of ``values`` (s), rounded; all None when there are none."""
    keys = [f"p{p}" for p in PERCENTILES] + ["max"]
    if not values:
        return dict.fromkeys(keys)
    data = np.array(values, dtype=float)  # (n,) s
    figures = [float(np.percentile(data, p)) for p in PERCENTILES] + [float(data.max())]
    return {k: round(v, 3) for k, v in zip(keys, figures)}


def summarize_rows(rows: list[dict], total: int, info, wall_time_s: float, interrupted: bool = False) -> dict:
    """The summary of the rows that finished (``total``: how many cases the sweep had). ``info``: the
    engine's :class:`~nudgebot.experiments.sweep.engine.EngineInfo`; ``wall_time_s``: the sweep's, s.

    ``overhead_per_case_s`` is the worker time not spent in cases — ``workers × (wall − startup)``
    less the cases' own time, per case: scheduling, transfers, idle workers at the end.
    """
    pushes = [r for r in rows if r["kind"] == "push"]
    bumps = [r for r in rows if r["kind"] == "bump"]

    def count(group: list[dict], outcome: str) -> int:
        return sum(r["outcome"] == outcome for r in group)

    corrected = [r for r in pushes if r["outcome"] == "corrected"]
    busy_s = sum(r.get("case_wall_s", 0.0) for r in rows)
    run_s = max(wall_time_s - info.startup_s, 1e-9)
    done = len(rows)
    return {
        "pushes": len(pushes),
        "corrected": len(corrected),
        "success_rate": round(len(corrected) / len(pushes), 4) if pushes else None,
        "wrong_target": count(pushes, "wrong_target"),
        "missed": count(pushes, "missed"),
        "incomplete": count(pushes, "incomplete"),
        "bumps": len(bumps),
        "false_corrections": count(bumps, "false_correction"),
        "bumps_incomplete": count(bumps, "incomplete"),
        "errors": sum(r["outcome"] == "error" for r in rows),
        "mass_latency_s": percentiles([r["mass_latency_s"] for r in corrected if r.get("mass_latency_s") is not None]),
        "commit_latency_s": percentiles([r["commit_latency_s"] for r in corrected
                                         if r.get("commit_latency_s") is not None]),
        "failing": sorted((r["case"] for r in rows if r["outcome"] not in ("corrected", "ok")), key=_case_order),
        "cases_done": done,
        "cases_total": total,
        "interrupted": interrupted,
        "wall_time_s": round(wall_time_s, 3),
        "startup_s": info.startup_s,
        "cases_per_min": round(60.0 * done / run_s, 2) if done else 0.0,
        "case_time_s": round(busy_s, 3),
        "overhead_per_case_s": round((info.workers * run_s - busy_s) / done, 3) if done else None,
        "engine": info.engine,
        "workers": info.workers,
    }


def _case_order(text: str) -> tuple[str, int]:
    kind, _, index = text.partition("-")
    return (kind, int(index) if index.isdigit() else -1)
