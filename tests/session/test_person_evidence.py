"""The loop with nobody touching the arm (issue 21): no interaction, no correction, and an action that cannot
get there says so early; a push that ends where the arm was going leaves it on its own attractor."""

from dataclasses import replace

import numpy as np
import pytest

from nudgebot.scenario import scenario_from_mapping
from nudgebot.session.config import SessionConfig
from nudgebot.session.events import EventLog
from nudgebot.sim.build import build_session


def run(mapping, seconds, moved=None, **config):
    """``moved``: objects put where the loader would refuse them (out of reach), after loading."""
    scenario = scenario_from_mapping(mapping, name="test")
    for name, position in (moved or {}).items():
        scenario = replace(scenario, scene=scenario.scene.with_position(name, position))
    session = build_session(scenario, EventLog(None), config=SessionConfig(belief_worker=False, **config))
    session.run(seconds, until_idle=True)
    session.close()
    return session


def of_type(session, kind):
    return [e for e in session.events.events if e["type"] == kind]


def test_an_unreachable_attractor_lowers_confidence_but_starts_no_interaction_and_stalls_early():
    # the first move: 0.25 m above 'fruit 0' needs the elbow folded past its limit. With the reach check
    # off the arm is sent anyway: it lags at the limit (c falls), nobody is there, so the belief stays on the
    # planned action (no interaction, no correction), and the stall is reported within seconds, not at 40 s
    objects = [{"name": "fruit 0", "category": "C", "position": [0.6, 0.16, 0.08]},
               {"name": "box 7", "category": "A", "position": [0.6, 0.3, 0.08]},
               {"name": "box 2", "category": "A", "position": [0.494, -0.065, 0.08]}]
    session = run({"objects": objects, "planner": {"backend": "scripted",
                                                    "replies": ["# Move ; fruit 0 &", "# Pick ; box 2 &"]}},
                  30.0, moved={"fruit 0": (0.274, 0.16, 0.08), "box 7": (0.401, 0.26, 0.08)}, reach_check=False)
    assert session.trace.column("confidence").min() < 0.7  # the arm's own lag, at the elbow limit
    assert of_type(session, "correction_started") == [] and session.corrections == []
    assert np.all(session.trace.column("resample_rate") == 0.0)  # no replenishment without a person
    stalled = of_type(session, "action_stalled")
    assert [e["action"] for e in stalled] == ["move 'fruit 0'"] and stalled[0]["t"] < 10.0
    assert [(a["action"], a["outcome"]) for a in session.actions] == [("move 'fruit 0'", "failed"),
                                                                       ("pick 'box 2'", "succeeded")]


def test_with_the_reach_check_the_unreachable_move_is_not_offered():
    objects = [{"name": "fruit 0", "category": "C", "position": [0.6, 0.16, 0.08]},
               {"name": "box 2", "category": "A", "position": [0.494, -0.065, 0.08]}]
    session = run({"objects": objects, "planner": {"backend": "scripted",
                                                    "replies": ["# Move ; fruit 0 &", "# Pick ; box 2 &"]}}, 20.0,
                  moved={"fruit 0": (0.274, 0.16, 0.08)})
    started = of_type(session, "session_started")[0]
    assert "move 'fruit 0'" in started["unreachable"]
    assert "# Move ; fruit 0 &" not in session.planner.backend.requests[0].choices
    assert [(a["action"], a["outcome"]) for a in session.actions] == [("pick 'box 2'", "succeeded")]
    assert session.corrections == [] and of_type(session, "correction_started") == []


def test_a_push_that_ends_where_the_arm_was_going_leaves_it_on_that_action_s_own_attractor():
    # the person pushes toward the planned place itself: an interaction, mapped back to the same action, which
    # must then complete at the dictionary's attractor (not wherever the estimate drifted)
    session = run({"scene": "kitchen", "robot": {"holding": "cooking pot"},
                   "planner": {"backend": "scripted", "replies": ["# Place ; on the counter &"]},
                   "human": {"push": [{"when": "place 'on the counter'", "to": "on the counter", "force_n": 15.0,
                                       "after_s": 0.5}]}}, 25.0)
    assert session.pushes and session.corrections == []
    assert [(a["action"], a["outcome"]) for a in session.actions] == [("place 'on the counter'", "succeeded")]


@pytest.mark.parametrize("feedforward", [True, False], ids=["feedforward", "damping-only"])
def test_a_free_30_cm_move_keeps_full_confidence(feedforward):
    session = run({"objects": [{"name": "cup", "category": "A", "position": [0.5, 0.3, 0.1]}],
                   "planner": {"backend": "scripted", "replies": ["# Move ; cup &"]}}, 12.0, feedforward=feedforward)
    assert [a["outcome"] for a in session.actions] == ["succeeded"]
    assert session.trace.column("confidence").min() >= 0.9
    peak = session.trace.column("error_trans_m_s").max()
    assert peak < (0.01 if feedforward else 0.03)  # measured 0.007 and 0.022 m/s (docs/design.md)
