"""Reach from rest over a grid of the scene check's band (docs/design.md "What the workspace check
accepts, the arm reaches"): for each attractor, what the reach check says and what the closed loop does.

    python tools/reach_grid.py [--quick] [--all]

Each grid point is the attractor of one action on one object (``move`` 0.25 m above it, or ``pick``
0.12 m above it where the object would be below the band), run from the rest pose with nobody there (with
the reach check off, so a refused point runs too); ``--all`` runs refused points as well, else only the
accepted ones. Prints one JSON line per point (flushed as it goes) and a summary line.
"""

from __future__ import annotations

import json
import math
import sys

import numpy as np

from nudgebot.robot.reach import rest_pose, why_unreachable
from nudgebot.scenario import PlannerSettings, RunSettings, Scenario
from nudgebot.session.config import SessionConfig
from nudgebot.session.events import EventLog
from nudgebot.sim.build import build_session
from nudgebot.task.actions import DOWN_QUAT, SemanticAction, Verb
from nudgebot.task.scene import Scene, SceneObject

RADII_M = (0.205, 0.35, 0.5, 0.65, 0.745)  # just inside the band: rounding stays in it
ANGLES_DEG = (0, 60, 120, 150, 180, -90, -150)
HEIGHTS_M = (-0.08, 0.2, 0.5)
QUICK = ((0.35, 0, 0.2), (0.65, 120, 0.5), (0.5, 180, 0.2), (0.745, -90, -0.08), (0.205, 90, 0.5))


def grid(quick: bool = False):
    if quick:
        yield from QUICK
        return
    for r in RADII_M:
        for a in ANGLES_DEG:
            for z in HEIGHTS_M:
                yield r, a, z


def run_point(radius_m: float, angle_deg: float, z_m: float, simulate_refused: bool = False) -> dict:
    x, y = radius_m * math.cos(math.radians(angle_deg)), radius_m * math.sin(math.radians(angle_deg))
    verb, height = (Verb.MOVE, 0.25) if z_m - 0.25 >= -0.2 else (Verb.PICK, 0.12)
    target = np.array([x, y, z_m])
    why = why_unreachable(target, DOWN_QUAT)
    out = {"radius_m": radius_m, "angle_deg": angle_deg, "z_m": z_m, "verb": verb.value,
           "accepted": why is None, "why": why}
    if why is not None and not simulate_refused:
        return out
    scene = Scene((SceneObject("mug", "A", (round(x, 4), round(y, 4), round(z_m - height, 4))),))
    action = SemanticAction(verb, "mug")
    distance = float(np.linalg.norm(target - rest_pose()[0]))
    scenario = Scenario(scene, PlannerSettings("scripted", (action.reply,)), (), (), RunSettings(seed=0), "grid")
    session = build_session(scenario, EventLog(None), config=SessionConfig(belief_worker=False,
                                                                           reach_check=False))
    session.run(6.0 + 25.0 * distance, until_idle=True)
    session.close()
    done = session.actions[0] if session.actions else None
    out.update(distance_m=round(distance, 3), outcome=done["outcome"] if done else "running",
               time_s=done["t_end"] if done else None,
               stalled=any(e["type"] == "action_stalled" for e in session.events.events))
    return out


if __name__ == "__main__":
    rows = []
    for point in grid("--quick" in sys.argv):
        rows.append(run_point(*point, simulate_refused="--all" in sys.argv))
        print(json.dumps(rows[-1]), flush=True)
    accepted = [r for r in rows if r["accepted"]]
    refused = [r for r in rows if not r["accepted"]]
    print(json.dumps({"points": len(rows), "accepted": len(accepted),
                      "accepted_reached": sum(r["outcome"] == "succeeded" for r in accepted),
                      "refused": len(refused),
                      "refused_but_reached": sum(r.get("outcome") == "succeeded" for r in refused),
                      "worst_time_per_m_s": max((r["time_s"] / max(r["distance_m"], 0.05) for r in accepted
                                                 if r["time_s"] is not None), default=None)}))
