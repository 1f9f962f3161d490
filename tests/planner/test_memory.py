"""Correction memory: keyed by situation and corrected action, newest wins, persisted as records."""

from __future__ import annotations

import pytest

from nudgebot.actions import SemanticAction
from nudgebot.errors import NudgebotError
from nudgebot.planner.memory import Correction, CorrectionMemory, Situation
from nudgebot.planner.prompts import PlannerState
from nudgebot.scene import kitchen

POT = kitchen().with_holdings(robot="cooking pot")
STATE = PlannerState.from_scene(POT, human_approaching="beans")
STOVE = SemanticAction.parse_text("place 'on the stove'")
COUNTER = SemanticAction.parse_text("place 'on the counter'")
SINK = SemanticAction.parse_text("place 'in the sink'")


def test_lookup_in_the_same_situation():
    memory = CorrectionMemory()
    memory.remember(STATE, COUNTER, STOVE)
    assert memory.lookup(STATE) == STOVE
    assert memory.lookup(STATE, proposed=COUNTER) == STOVE
    assert memory.lookup(STATE, proposed=SINK) is None  # that planner action was never corrected
    # robot_approaching and the previous-step fields are not part of the situation
    again = PlannerState.from_scene(POT, human_approaching="beans", robot_approaching="on the counter",
                                    correction=STOVE)
    assert memory.lookup(again) == STOVE


@pytest.mark.parametrize("change", [
    {"human_approaching": "lettuce"},
    {"human_approaching": None},
    {"human_holding": "cutting board"},
])
def test_a_different_situation_finds_nothing(change):
    memory = CorrectionMemory()
    memory.remember(STATE, COUNTER, STOVE)
    fields = {"human_approaching": "beans", **change}
    scene = POT.with_holdings(human=fields.pop("human_holding", None))
    assert memory.lookup(PlannerState.from_scene(scene, **fields)) is None


def test_robot_holding_is_part_of_the_situation():
    memory = CorrectionMemory()
    memory.remember(STATE, COUNTER, STOVE)
    other = PlannerState.from_scene(kitchen().with_holdings(robot="gallon of water"), human_approaching="beans")
    assert memory.lookup(other) is None


def test_newest_correction_wins():
    memory = CorrectionMemory()
    memory.remember(STATE, COUNTER, STOVE)
    memory.remember(STATE, STOVE, SINK)
    assert memory.lookup(STATE) == SINK
    memory.remember(STATE, COUNTER, STOVE)  # remembered again: newest once more
    assert memory.lookup(STATE) == STOVE
    assert len(memory) == 2


def test_the_same_holdings_at_two_steps_are_told_apart_by_the_previous_action():
    # a task holds the pot twice: after picking it (-> stove) and after pouring (-> sink)
    picked = SemanticAction.parse_text("pick 'cooking pot'")
    poured = SemanticAction.parse_text("untilt 'gallon of water'")
    first = PlannerState.from_scene(POT, human_approaching="beans", last_action=picked, last_outcome="succeeded")
    later = PlannerState.from_scene(POT, human_approaching="beans", last_action=poured, last_outcome="succeeded")
    memory = CorrectionMemory()
    memory.remember(first, COUNTER, STOVE)
    memory.remember(later, COUNTER, SINK)
    assert memory.lookup(first) == STOVE and memory.lookup(later) == SINK
    # after some other action: the newest correction of the situation
    other = PlannerState.from_scene(POT, human_approaching="beans")
    assert memory.lookup(other) == SINK
    # and the step survives the history round trip
    replayed = CorrectionMemory()
    for correction in (memory.entry(first), memory.entry(later)):
        replayed.apply_record({"type": "correction", **correction.to_record()})
    assert replayed.lookup(first) == STOVE and replayed.lookup(later) == SINK


def test_only_valid_actions_are_returned():
    memory = CorrectionMemory()
    memory.remember(STATE, COUNTER, STOVE)
    restricted = PlannerState(robot_holding="cooking pot", human_approaching="beans", valid_actions=(COUNTER,))
    assert memory.lookup(restricted) is None
    assert memory.lookup(restricted, proposed=COUNTER) is None


def test_forget():
    memory = CorrectionMemory()
    memory.remember(STATE, COUNTER, STOVE)
    memory.remember(STATE, SINK, STOVE)
    assert memory.forget(STATE, STOVE) == 2
    assert memory.lookup(STATE) is None and len(memory) == 0


def test_validation():
    memory = CorrectionMemory()
    with pytest.raises(NudgebotError, match="corrected to itself"):
        memory.remember(STATE, STOVE, STOVE)
    with pytest.raises(NudgebotError, match="SemanticAction"):
        memory.remember(STATE, COUNTER, "place 'on the stove'")
    with pytest.raises(NudgebotError, match="PlannerState"):
        memory.lookup({"robot_holding": "cooking pot"})


def test_records_round_trip_and_replay():
    memory = CorrectionMemory()
    correction = memory.remember(STATE, COUNTER, STOVE)
    record = {"type": "correction", **correction.to_record()}
    assert Correction.from_record(record) == correction
    rebuilt = CorrectionMemory()
    rebuilt.apply_record(record)
    assert rebuilt.lookup(STATE) == STOVE
    rebuilt.apply_record({"type": "outcome", "situation": dict(Situation.of(STATE)._asdict()),
                          "action": STOVE.text, "outcome": "succeeded"})
    assert rebuilt.lookup(STATE) == STOVE
    rebuilt.apply_record({"type": "outcome", "situation": dict(Situation.of(STATE)._asdict()),
                          "action": STOVE.text, "outcome": "failed"})
    assert rebuilt.lookup(STATE) is None
    rebuilt.apply_record({"type": "interaction"})  # other record types are not memory's business


@pytest.mark.parametrize("record", [
    {"type": "correction", "situation": "pot", "corrected_to": "place 'on the stove'"},
    {"type": "correction", "situation": {"robot_holding": 3}, "corrected_to": "place 'on the stove'"},
    {"type": "correction", "situation": {}, "corrected_to": None},
    {"type": "correction", "situation": {}, "corrected_to": "fly"},
])
def test_malformed_records_raise_nudgebot_error(record):
    with pytest.raises(NudgebotError):
        CorrectionMemory().apply_record(record)
