"""A 30 cm free move, nobody touching the arm: tracking error and confidence, with and without the
feed-forward of the DS's acceleration (docs/design.md "Free motion tracks its DS").

    python tools/free_move.py

The move: from the rest pose, the hand at (0.5, 0, 0.35) m, to 0.25 m above an object at
(0.5, 0.3, 0.1) m, i.e. 30 cm sideways, as a scripted `move`. Prints one line per setting.
"""

from __future__ import annotations

import json
import sys

from nudgebot.scenario import scenario_from_mapping
from nudgebot.session.config import SessionConfig
from nudgebot.session.events import EventLog
from nudgebot.sim.build import build_session

SCENE = {"objects": [{"name": "cup", "category": "A", "position": [0.5, 0.3, 0.1]}],
         "planner": {"backend": "scripted", "replies": ["# Move ; cup &"]}}


def measure(feedforward: bool) -> dict:
    try:
        config = SessionConfig(feedforward=feedforward, belief_worker=False)
    except TypeError:  # a checkout from before the feed-forward: the paper's law is all there is
        if feedforward:
            return {"feedforward": True, "unavailable": True}
        config = SessionConfig(belief_worker=False)
    session = build_session(scenario_from_mapping(SCENE, name="free-move"), EventLog(None), seed=0, config=config)
    session.run(12.0, until_idle=True)
    session.close()
    trace = session.trace
    t, c = trace.column("t"), trace.column("confidence")
    error, error_rot = trace.column("error_trans_m_s"), trace.column("error_rot_rad_s")
    moving = t <= (session.actions[0]["t_end"] if session.actions else t[-1])
    return {"feedforward": feedforward, "completed_s": session.actions[0]["t_end"] if session.actions else None,
            "outcome": session.actions[0]["outcome"] if session.actions else None,
            "peak_error_m_s": round(float(error[moving].max()), 4),
            "mean_error_m_s": round(float(error[moving].mean()), 4),
            "peak_error_rot_rad_s": round(float(error_rot[moving].max()), 4),
            "min_confidence": round(float(c[moving].min()), 3),
            "interactions": sum(e["type"] == "correction_started" for e in session.events.events),
            "corrections": len(session.corrections)}


if __name__ == "__main__":
    for setting in (False, True):
        json.dump(measure(setting), sys.stdout)
        print()
