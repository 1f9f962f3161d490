"""A session's snapshot: plain JSON, the running action, a belief read-out that sums to one."""

import json

import pytest

from nudgebot.scenario import scenario_from_mapping
from nudgebot.session.events import EventLog
from nudgebot.session.snapshot import session_snapshot
from nudgebot.sim.build import build_session


def test_a_snapshot_mid_action_is_json_and_reports_the_action_and_the_belief():
    scenario = scenario_from_mapping({"scene": "kitchen", "robot": {"holding": "cooking pot"},
                                      "planner": {"backend": "scripted", "replies": ["# Place ; on the stove &"]}},
                                     "snapshot")
    session = build_session(scenario, EventLog(None), seed=0)
    try:
        session.run(0.5)
        snapshot = json.loads(json.dumps(session_snapshot(session, max_particles=50)))
    finally:
        session.close()
    assert snapshot["t"] == pytest.approx(0.5)
    assert snapshot["action"] == snapshot["planned"] == "place 'on the stove'"
    assert snapshot["robot_holding"] == "cooking pot" and not snapshot["thinking"]
    assert sum(snapshot["mass"].values()) == pytest.approx(1.0, abs=0.01)
    assert 0 < len(snapshot["particles"]) <= 50 and all(len(p) == 3 for p in snapshot["particles"])
    assert len(snapshot["link_positions"]) >= 7 and 0.0 <= snapshot["confidence"] <= 1.0
