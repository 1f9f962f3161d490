"""A run's figures, as ``summary.json`` holds them."""

from __future__ import annotations

import numpy as np


def summarize(session) -> dict:
    """The run's figures, as summary.json holds them."""
    world = session.world
    wall = max(session.wall_time_s, 1e-9)
    latencies = [c["t_detected"] - c["t_push_start"] for c in session.corrections]
    return {
        "scenario": session.scenario.name,
        "backend": getattr(session.planner.backend, "name", "?"),
        "memory": session.planner.memory_mode,
        "actions": session.actions,
        "running_at_end": None if session.running_action is None else session.running_action.text,
        "corrections": session.corrections,
        "correction_latency_s": [round(v, 3) for v in latencies],
        "pushes": [{"to": r.target, "during": r.during, "bump": r.bump, "t_start": round(r.t_start, 3),
                    "t_end": None if r.t_end is None else round(r.t_end, 3),
                    "peak_force_n": round(r.peak_force_n, 2), "impulse_ns": round(r.impulse_ns, 3)}
                   for r in (session.pushes)],
        "rejected_replies": session.rejected_replies,
        "unreachable": [a.text for a in session.unreachable_actions],
        "holdings": {"robot": world.robot_holding, "human": world.human_holding},
        "ee_position": np.round(session.robot.read().ee_position, 4).tolist(),
        "object_positions": {k: np.round(v, 4).tolist() for k, v in world.positions.items()},
        "sim_time_s": round(session.time_s, 3),
        "wall_time_s": round(session.wall_time_s, 3),
        "real_time_factor": round(session.time_s / wall, 2),
    }
