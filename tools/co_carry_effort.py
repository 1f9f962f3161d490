"""What the person feels carrying the 3 kg pot, alone and with the robot (docs/design.md "Co-carry").

    python tools/co_carry_effort.py

The built-in co_carry_pot kitchen: the robot holds the pot, ``co-carry 'cooking pot'``, then
``place 'on the stove'`` with the person leading it there (a lead in agreement). The simulated person
(nudgebot.sim.co_carry_person) lifts whatever part of the weight keeps the pot at the height they
want it at; their force is recorded from a second after they took hold until the pot is down.
"Alone" is the robot bearing none of the weight (``robot_share = 0``: it only follows); "with the
robot" its default share (0.6). Then the same carry with the person letting go 1.5 s into a move:
how far the pot sank and how soon the robot said so. Prints one JSON line per run.
"""

from __future__ import annotations

import json

import numpy as np

from nudgebot.scenario import scenario_from_mapping
from nudgebot.session.co_carry import CoCarryConfig
from nudgebot.session.config import SessionConfig
from nudgebot.session.events import EventLog
from nudgebot.sim.build import build_session
from nudgebot.sim.co_carry_person import CoCarryPerson, CoCarryPersonConfig, toward
from nudgebot.sim.human import SimulatedHuman

POT = {"name": "cooking pot", "category": "A", "position": [0.66, 0.10, 0.0], "heavy": True, "mass_kg": 3.0}


def run(replies, share: float, person: CoCarryPersonConfig, goal, seconds: float):
    scenario = scenario_from_mapping({"scene": "kitchen", "objects": [POT], "robot": {"holding": "cooking pot"},
                                      "planner": {"backend": "scripted", "replies": replies}}, name="effort")
    human = CoCarryPerson(SimulatedHuman((), ()), {"cooking pot": 3.0}, goal, person)
    config = SessionConfig(belief_worker=False, co_carry=CoCarryConfig(robot_share=share))
    session = build_session(scenario, EventLog(None), config=config, human=human)
    session.run(seconds)
    return session, human


def main() -> None:
    weight = 3.0 * 9.81
    for label, share in (("alone (robot_share 0)", 0.0), ("with the robot (robot_share 0.6)", 0.6)):
        session, human = run(["# Co-carry ; cooking pot &", "# Place ; on the stove &"], share,
                             CoCarryPersonConfig(), toward("on the stove"), 20.0)
        outcomes = [(a["action"], a["outcome"]) for a in session.actions]
        print(json.dumps({"carry": label, "pot_weight_n": round(weight, 2), **human.effort(),
                          "corrections": len(session.corrections), "actions": outcomes}))
    session, human = run(["# Co-carry ; cooking pot &", "# Move ; cutting board &"], 0.6,
                         CoCarryPersonConfig(let_go_after_s=1.5), None, 16.0)
    ended = [e for e in session.events.events if e["type"] == "co_carry_ended"]
    started = [e for e in session.events.events if e["type"] == "action_started"]
    t_let_go = started[-1]["t"] + 1.5
    t, z = session.trace.column("t"), session.trace.column("ee_z")
    before = z[t <= t_let_go][-1]
    after = z[t >= t_let_go]
    print(json.dumps({"let_go_at_s": round(t_let_go, 3), "said_at_s": ended[0]["t"] if ended else None,
                      "reason": ended[0]["reason"] if ended else None,
                      "sank_mm": round(1000 * (before - after.min()), 1),
                      "held_still_mm": round(1000 * float(np.ptp(after[-100:])), 2),
                      "payload_kg": round(session.robot.payload_kg, 3),
                      "holdings": [session.world.robot_holding, session.world.human_holding]}))


if __name__ == "__main__":
    main()
