"""The viewer attached to a real arm (franky-sim's FR3 behind libfranka): live snapshots from the arm's
session, a person's push seen as a correction, no mouse drag, a clean stop."""

from __future__ import annotations

import numpy as np
import pytest

from nudgebot.errors import NudgebotError
from nudgebot.real.calibration import franka_config
from nudgebot.robot.franka.arm import FrankaRobot
from nudgebot.robot.franka.reach import fr3_reachable, why_fr3_unreachable
from nudgebot.scenario import scenario_from_mapping
from nudgebot.task.actions import Verb, attractor_pose
from nudgebot.task.reach_check import loading_for
from nudgebot.viewer.arm_runner import ArmRunner

pytestmark = pytest.mark.slow  # a real-time FR3 loop against franky-sim

STOVE = [0.5, 0.2, 0.15]  # m, the FR3's base frame
SCENARIO = {"objects": [{"name": "pot", "category": "A", "position": [0.35, 0.0, 0.15]},
                        {"name": "counter", "category": "B", "position": [0.5, -0.2, 0.15]},
                        {"name": "stove", "category": "B", "position": STOVE}],
            "robot": {"holding": "pot"},
            "planner": {"backend": "scripted", "replies": ["# Place ; counter &"]}}


def test_the_page_follows_the_arm_and_sees_the_persons_correction(start_franka_server, fr3_calibration):
    stove = attractor_pose(Verb.PLACE, np.array(STOVE))[0]
    server = start_franka_server(guide_to=stove.tolist(), force_n=20.0, onset_s=1.0)  # joint friction on
    robot = FrankaRobot(server.host, franka_config(fr3_calibration)[0])
    with loading_for("fr3"):
        scenario = scenario_from_mapping(SCENARIO, "arm view")
    runner = ArmRunner(scenario, robot, reachable=fr3_reachable,
                       why_unreachable=why_fr3_unreachable, arm_name="FR3")
    runner.start()
    try:
        version, state = runner.wait_state(0, 60.0)
        snapshot = state["snapshot"]
        assert len(snapshot["link_positions"]) == 9 and len(snapshot["ee_position"]) == 3
        fr3 = runner.arm_model()          # franky-sim's FR3, posed by the arm's joint angles
        assert fr3.name == "fr3" and len(snapshot["bodies"]) == len(fr3.bodies)
        link7 = snapshot["bodies"][fr3.bodies.index("fr3_link7")][:3]
        np.testing.assert_allclose(link7, snapshot["link_positions"][7], atol=2e-3)
        assert set(snapshot["objects"]) == {"pot", "counter", "stove"}
        with pytest.raises(NudgebotError, match="push the arm itself"):
            runner.drag.set([0.5, 0.0, 0.3])
        with pytest.raises(NudgebotError, match="fixed"):
            runner.switch_backend("local")
        seen = set()
        for _ in range(600):  # up to 60 s of published states
            version, state = runner.wait_state(version, 1.0)
            seen |= {e["type"] for e in runner.events_since(0)}
            if "action_completed" in seen and "correction_detected" in seen:
                break
        assert {"correction_started", "correction_detected", "action_completed"} <= seen
        corrected = [e for e in runner.events_since(0) if e["type"] == "correction_detected"]
        assert (corrected[0]["from"], corrected[0]["to"]) == ("place 'counter'", "place 'stove'")
        version, state = runner.wait_state(version, 5.0)   # a state published after the completion was seen
        assert state["snapshot"]["robot_holding"] is None and state["viewer"]["error"] is None
    finally:
        runner.stop()
    timing = robot.timing
    # over a second of the arm's clock: the states the loop answered and those it missed (a loaded
    # machine misses more; their sum is the arm's, not the machine's)
    assert not robot.connected and timing.errors == 0 and timing.cycles > 0
    assert timing.cycles + timing.missed_states > 1000
