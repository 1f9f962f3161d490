"""Every step is remembered: an action the person let run as accepted, a corrected one as its correction."""

import pytest

from nudgebot.scenario import scenario_from_mapping
from nudgebot.session.config import SessionConfig
from nudgebot.session.events import EventLog
from nudgebot.sim.build import build_session


def run(mapping, seconds):
    session = build_session(scenario_from_mapping({"scene": "kitchen", **mapping}, name="test"), EventLog(None),
                            config=SessionConfig(belief_worker=False))
    session.run(seconds, until_idle=True)
    return session


@pytest.mark.slow
def test_actions_let_run_are_remembered_as_accepted_where_they_were_chosen():
    session = run({"planner": {"backend": "scripted", "replies": ["# Pick ; cooking pot &", "# Place ; on the stove &"]}},
                  40.0)
    remembered = list(session.planner.memory)
    assert [(c.corrected_to.text, c.accepted) for c in remembered] == [
        ("pick 'cooking pot'", True), ("place 'on the stove'", True)]
    # the place was chosen holding the pot, with the pick just done and the other containers where they stood
    place = remembered[1].situation
    assert place.robot_holding == "cooking pot" and place.last_action.text == "pick 'cooking pot'"
    assert dict(place.placements) == {"cutting board": None, "gallon of water": None}


@pytest.mark.slow
def test_a_corrected_action_is_remembered_as_its_correction_not_as_accepted():
    session = run({"robot": {"holding": "cooking pot"},
                   "planner": {"backend": "scripted", "replies": ["# Place ; on the counter &"]},
                   "human": {"push": [{"when": "place 'on the counter'", "to": "on the stove", "force_n": 15.0,
                                       "after_s": 0.5}]}}, 20.0)
    assert len(session.corrections) == 1
    remembered = list(session.planner.memory)
    assert [(c.corrected_from.text, c.corrected_to.text, c.accepted) for c in remembered] == [
        ("place 'on the counter'", "place 'on the stove'", False)]
