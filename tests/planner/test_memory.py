"""Correction memory: keyed by situation and corrected action, newest wins, persisted as records."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nudgebot.errors import NudgebotError
from nudgebot.planner.backends.scripted import ScriptedBackend
from nudgebot.planner.memory import Correction, CorrectionMemory, Situation
from nudgebot.planner.planner import Planner
from nudgebot.planner.prompts import PlannerState
from nudgebot.sim.task_person import COOKING_BEANS
from nudgebot.task.actions import SemanticAction, holding_after
from nudgebot.task.scene import kitchen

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
    # robot_approaching is not part of the situation
    again = PlannerState.from_scene(POT, human_approaching="beans", robot_approaching="on the counter")
    assert memory.lookup(again) == STOVE


def test_what_just_happened_is_part_of_the_situation():
    memory = CorrectionMemory()
    memory.remember(STATE, COUNTER, STOVE)  # at the start: no last action
    picked = SemanticAction.parse_text("pick 'cooking pot'")
    for fields in ({"last_action": picked, "last_outcome": "succeeded"},
                   {"last_action": picked, "last_outcome": "failed"}):
        assert memory.lookup(PlannerState.from_scene(POT, human_approaching="beans", **fields)) is None
    after_pick = PlannerState.from_scene(POT, human_approaching="beans", last_action=picked, last_outcome="succeeded")
    memory.remember(after_pick, SINK, COUNTER)
    assert memory.lookup(after_pick) == COUNTER and memory.lookup(STATE) == STOVE
    # reached through a correction or not, the step just done is the same: so is the situation
    assert memory.lookup(PlannerState.from_scene(POT, human_approaching="beans", last_action=picked,
                                                 last_outcome="succeeded", correction=picked)) == COUNTER


def test_a_correction_under_way_is_the_corrected_steps_situation():
    # the paper's Interaction 4: pushed over the stove with the pot still in hand, nothing reported done
    picked = SemanticAction.parse_text("pick 'cooking pot'")
    corrected_step = PlannerState.from_scene(POT, human_approaching="beans", last_action=picked,
                                             last_outcome="succeeded")
    memory = CorrectionMemory()
    memory.remember(corrected_step, COUNTER, STOVE)
    pushed = SemanticAction.parse_text("move 'on the stove'")
    under_way = PlannerState.from_scene(POT, human_approaching="beans", correction=STOVE, executed=pushed)
    assert memory.lookup(under_way) == STOVE
    # a correction to elsewhere, or other holdings, are not it
    assert memory.lookup(PlannerState.from_scene(POT, human_approaching="beans", correction=SINK)) is None
    assert memory.lookup(PlannerState.from_scene(POT, human_approaching="lettuce", correction=STOVE)) is None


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
    # after some other action it is another situation: no correction from either step is hinted
    other = PlannerState.from_scene(POT, human_approaching="beans")
    assert memory.lookup(other) is None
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
    rebuilt.apply_record({"type": "outcome", "situation": Situation.of(STATE).to_record(),
                          "action": STOVE.text, "outcome": "succeeded"})
    assert rebuilt.lookup(STATE) == STOVE
    rebuilt.apply_record({"type": "outcome", "situation": Situation.of(STATE).to_record(),
                          "action": STOVE.text, "outcome": "failed"})
    assert rebuilt.lookup(STATE) is None
    rebuilt.apply_record({"type": "interaction"})  # other record types are not memory's business


@pytest.mark.parametrize("record", [
    {"type": "correction", "situation": "pot", "corrected_to": "place 'on the stove'"},
    {"type": "correction", "situation": {"robot_holding": 3}, "corrected_to": "place 'on the stove'"},
    {"type": "correction", "situation": {}, "corrected_to": None},
    {"type": "correction", "situation": {}, "corrected_to": "fly"},
    {"type": "correction", "situation": {"last_action": None, "last_outcome": "succeeded"},
     "corrected_to": "place 'on the stove'"},
    {"type": "correction", "situation": {"last_action": "pick 'cooking pot'", "last_outcome": "maybe"},
     "corrected_to": "place 'on the stove'"},
])
def test_malformed_records_raise_nudgebot_error(record):
    with pytest.raises(NudgebotError):
        CorrectionMemory().apply_record(record)


def test_an_action_corrected_away_in_a_situation_is_never_returned_for_it():
    memory = CorrectionMemory()
    memory.remember(STATE, COUNTER, STOVE)  # the person wanted the stove ...
    memory.remember(STATE, STOVE, SINK)     # ... then, at the same step, pushed it from the stove to the sink
    restricted = PlannerState(robot_holding="cooking pot", human_approaching="beans", valid_actions=(STOVE, COUNTER))
    assert memory.lookup(restricted) is None  # the sink is not possible here; the stove was corrected away
    assert memory.lookup(STATE) == SINK


def _task_states(steps):
    """The planner states of an episode of ``steps`` (wanted action, hand) done in order, each succeeding."""
    scene, last, states = kitchen(), None, []
    for action, hand in steps:
        fields = {} if last is None else {"last_action": last, "last_outcome": "succeeded"}
        states.append(PlannerState.from_scene(scene, human_approaching=hand, **fields))
        scene, last = scene.with_holdings(robot=holding_after(action, scene.robot_holding)), action
    return states


def test_a_task_holding_the_same_things_at_several_steps_gets_each_steps_own_correction():
    steps = [(s.wanted, None) for s in COOKING_BEANS]  # the hand at rest throughout: the holdings repeat
    states = _task_states(steps)
    # steps 4, 5 and 6 (tilt, untilt, place) all hold the gallon, the person's hand empty, approaching nothing
    assert len({Situation.of(s).holdings for s in states[3:]}) == 1
    memory = CorrectionMemory()
    tilt, untilt, counter = (s.wanted for s in COOKING_BEANS[3:])
    memory.remember(states[3], SemanticAction.parse_text("move 'on the stove'"), tilt)
    assert [memory.lookup(s) for s in states] == [None, None, None, tilt, None, None]  # step 6: no tilt
    memory.remember(states[5], tilt, counter)  # at step 6 the planner followed the wrong hint and was corrected
    # the next episode: each step gets its own correction; tilt is hinted only where it was wanted
    assert [memory.lookup(s) for s in _task_states(steps)] == [None, None, None, tilt, None, counter]


def test_records_of_the_older_form_are_read():
    picked = SemanticAction.parse_text("pick 'cooking pot'")
    after_pick = PlannerState.from_scene(POT, human_approaching="beans", last_action=picked, last_outcome="succeeded")
    old = {"type": "correction",
           "situation": {"robot_holding": "cooking pot", "human_holding": None, "human_approaching": "beans"},
           "corrected_from": COUNTER.text, "corrected_to": STOVE.text, "after": picked.text,
           "state": after_pick.to_dict()}
    memory = CorrectionMemory()
    memory.apply_record(old)
    assert memory.lookup(after_pick) == STOVE and memory.lookup(STATE) is None
    # an older outcome record names no last action: its failure forgets the action at any
    memory.apply_record({"type": "outcome", "situation": old["situation"], "action": STOVE.text, "outcome": "failed"})
    assert len(memory) == 0
    # the newer form round-trips with what just happened
    correction = memory.remember(after_pick, COUNTER, STOVE)
    record = {"type": "correction", **correction.to_record()}
    assert record["situation"]["last_action"] == picked.text and record["situation"]["last_outcome"] == "succeeded"
    assert Correction.from_record(record) == correction


def test_in_the_cooking_task_the_planner_hints_a_correction_only_at_its_own_step():
    steps = [(s.wanted, None) for s in COOKING_BEANS]
    wanted = [s.wanted for s in COOKING_BEANS]
    planner = Planner(ScriptedBackend([a.reply for a in wanted] * 2), memory_mode="hint", scene=kitchen())
    hinted = []
    for episode in range(2):
        for k, state in enumerate(_task_states(steps)):
            decision = planner.decide(state)
            hinted.append("Choose that action" in decision.prompt)
            if episode == 0 and k == 3:  # step 4: the person pushed the robot from the stove to the tilt
                planner.record_correction(state, SemanticAction.parse_text("move 'on the stove'"), wanted[3])
    assert hinted == [False] * 6 + [False, False, False, True, False, False]


POOL = _task_states([(s.wanted, None) for s in COOKING_BEANS]) + _task_states(
    [(s.wanted, "beans") for s in COOKING_BEANS])  # 12 states; holdings repeat across steps and hands


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.integers(0, len(POOL) - 1), st.integers(0, 40), st.integers(0, 40)), max_size=25))
def test_a_hint_is_the_newest_valid_correction_of_its_own_situation_never_one_corrected_away(draws):
    memory, log = CorrectionMemory(), []  # log: (situation, from, to), oldest first
    for index, a, b in draws:
        state = POOL[index]
        actions = state.valid_actions
        corrected_from, corrected_to = actions[a % len(actions)], actions[b % len(actions)]
        if corrected_from == corrected_to:
            continue
        memory.remember(state, corrected_from, corrected_to)
        log.append((Situation.of(state), corrected_from, corrected_to))
    for state in POOL:
        found = memory.entry(state)
        mine = [(f, t) for s, f, t in log if s == Situation.of(state)]
        if found is None:
            assert not mine or mine[-1][1] not in state.valid_actions
            continue
        assert found.situation == Situation.of(state) and found.corrected_to in state.valid_actions
        last = max(i for i, (f, t) in enumerate(mine) if t == found.corrected_to and f == found.corrected_from)
        assert all(f != found.corrected_to for f, _ in mine[last + 1:])  # not corrected away since
        if mine[-1][1] in state.valid_actions:
            assert found.corrected_to == mine[-1][1]  # the newest correction wins


# ------------------------------------------------------------ accepted steps and where things stand

GALLON = SemanticAction.parse_text("pick 'gallon of water'")
TILT = SemanticAction.parse_text("tilt 'cooking pot'")


def _states_of(scene, steps):
    """The planner states before each of ``steps`` done in order from ``scene`` (objects moved as placed)."""
    from nudgebot.task.state import scene_after

    last, states = None, []
    for action in steps:
        fields = {} if last is None else {"last_action": last, "last_outcome": "succeeded"}
        states.append(PlannerState.from_scene(scene, **fields))
        scene, last = scene_after(scene, action), action
    return states


# the held-out task of docs/history.md: the gallon is picked twice, with the same holdings and last action
GALLON_TWICE = [SemanticAction.parse_text(t) for t in (
    "pick 'gallon of water'", "place 'in the sink'", "pick 'cooking pot'", "place 'on the counter'",
    "pick 'gallon of water'", "tilt 'cooking pot'", "untilt 'cooking pot'", "place 'on the stove'")]


def test_two_steps_with_the_same_holdings_and_last_action_are_told_apart_by_where_things_stand():
    states = _states_of(kitchen(), GALLON_TWICE)
    first, second = states[1], states[5]   # both: holding the gallon, just picked it
    assert Situation.of(first)[:5] == Situation.of(second)[:5]
    assert Situation.of(first) != Situation.of(second)
    assert dict(first.placements)["cooking pot"] is None and dict(second.placements)["cooking pot"] == "on the counter"
    memory = CorrectionMemory()
    memory.remember(first, TILT, SINK)
    memory.remember(second, SINK, TILT)
    assert memory.lookup(first) == SINK and memory.lookup(second) == TILT
    replayed = CorrectionMemory()
    for correction in memory:
        replayed.apply_record({"type": "correction", **correction.to_record()})
    assert replayed.lookup(first) == SINK and replayed.lookup(second) == TILT


def test_an_accepted_action_is_remembered_for_its_situation_and_a_newer_correction_wins():
    memory = CorrectionMemory()
    accepted = memory.accept(STATE, STOVE)
    assert accepted.accepted and accepted.corrected_from is None
    assert memory.lookup(STATE) == STOVE
    assert memory.lookup(STATE, proposed=COUNTER) is None  # nothing was corrected
    memory.remember(STATE, STOVE, SINK)     # later the person corrects it away: the correction is newer
    assert memory.lookup(STATE) == SINK
    memory.accept(STATE, COUNTER)           # and later lets another action run there: newest wins
    assert memory.lookup(STATE) == COUNTER
    assert memory.forget(STATE, COUNTER) == 1 and memory.lookup(STATE) == SINK
    with pytest.raises(NudgebotError, match="no corrected_from"):
        Correction(Situation.of(STATE), COUNTER, STOVE, accepted=True)


def test_accepted_outcome_records_replay_and_malformed_ones_raise():
    situation = Situation.of(STATE).to_record()
    memory = CorrectionMemory()
    memory.apply_record({"type": "outcome", "situation": situation, "action": STOVE.text, "outcome": "succeeded",
                         "accepted": False})
    assert memory.lookup(STATE) is None and len(memory) == 0
    memory.apply_record({"type": "outcome", "situation": situation, "action": STOVE.text, "outcome": "succeeded",
                         "accepted": True})
    assert memory.lookup(STATE) == STOVE
    assert list(memory)[0].accepted
    for bad in ({"accepted": True, "outcome": "failed"}, {"accepted": "yes", "outcome": "succeeded"}):
        with pytest.raises(NudgebotError, match="accepted"):
            memory.apply_record({"type": "outcome", "situation": situation, "action": STOVE.text, **bad})


def test_a_record_without_placements_fits_wherever_things_stand():
    states = _states_of(kitchen(), GALLON_TWICE)
    record = {"type": "correction", **CorrectionMemory().remember(states[1], TILT, SINK).to_record()}
    del record["situation"]["placements"]
    memory = CorrectionMemory()
    memory.apply_record(record)
    assert memory.lookup(states[1]) == SINK and memory.lookup(states[5]) == SINK
    with pytest.raises(NudgebotError, match="placements"):
        CorrectionMemory().apply_record({**record, "situation": {**record["situation"], "placements": ["pot"]}})


def test_in_the_gallon_task_every_step_of_episode_two_is_hinted_with_what_episode_one_did():
    states = _states_of(kitchen(), GALLON_TWICE)
    planner = Planner(ScriptedBackend([a.reply for a in GALLON_TWICE] * 2), memory_mode="hint", scene=kitchen())
    hints = []
    for episode in range(2):
        for k, (state, wanted) in enumerate(zip(states, GALLON_TWICE)):
            decision = planner.decide(state)
            hints.append(decision.prompt.partition("Last time")[2])
            corrected = episode == 0 and k == 5   # the tilt was corrected from the sink; every other step ran
            if corrected:
                planner.record_correction(state, SINK, wanted)
            planner.record_outcome(state, wanted, "succeeded", accepted=not corrected)
    assert hints[:8] == [""] * 8
    for k, (hint, wanted) in enumerate(zip(hints[8:], GALLON_TWICE)):
        assert wanted.reply in hint
        assert ("corrected the robot to" in hint) == (k == 5) and ("let it run" in hint) == (k != 5)
    with pytest.raises(NudgebotError, match="accepted"):
        planner.record_outcome(states[0], GALLON_TWICE[0], "failed", accepted=True)


def test_what_ends_a_step_after_failed_tries_is_remembered_where_the_step_began(tmp_path):
    # episode 1: the first correction's action stalls (failed), the person corrects again from there and
    # that one succeeds; the next episode meets the step where it began, with nothing failed before it
    from nudgebot.planner.history import History

    picked = SemanticAction.parse_text("pick 'cooking pot'")
    start = PlannerState.from_scene(POT, human_approaching="beans", last_action=picked, last_outcome="succeeded")
    after_failure = PlannerState.from_scene(POT, human_approaching="beans", last_action=COUNTER,
                                            last_outcome="failed")
    path = tmp_path / "h.jsonl"
    planner = Planner(ScriptedBackend(["# Place ; in the sink &"] * 3), memory_mode="hint", scene=kitchen(),
                      history=History(path))
    planner.decide(start)
    planner.record_correction(start, SINK, COUNTER)
    planner.record_outcome(start, COUNTER, "failed")
    assert planner.memory.lookup(start) is None  # the corrected action failed there: forgotten
    planner.decide(after_failure)
    planner.record_correction(after_failure, SINK, STOVE)
    planner.record_outcome(after_failure, STOVE, "succeeded")
    assert planner.memory.lookup(after_failure) == STOVE and planner.memory.lookup(start) == STOVE
    assert "# Place ; on the stove &" in planner.decide(start).prompt.partition("Last time")[2]
    planner.history.close()
    assert History.resume(path).memory.lookup(start) == STOVE  # the history file replays it

    # an action the person lets run after a failed try is accepted where the step began too
    accepting = Planner(ScriptedBackend(["# Place ; in the sink &"] * 2), memory_mode="hint", scene=kitchen())
    accepting.record_outcome(start, COUNTER, "failed")
    accepting.record_outcome(after_failure, STOVE, "succeeded", accepted=True)
    assert accepting.memory.lookup(start) == STOVE
    # with no step known to have begun before the failure, only the state itself remembers
    fresh = Planner(ScriptedBackend(["# Place ; in the sink &"]), memory_mode="hint", scene=kitchen())
    fresh.record_outcome(after_failure, STOVE, "succeeded", accepted=True)
    assert fresh.memory.lookup(start) is None and fresh.memory.lookup(after_failure) == STOVE
