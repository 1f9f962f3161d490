"""Asking by waiting, closed loop: a nudge chooses among the candidates, no nudge takes the top one."""

from dataclasses import replace

import numpy as np
import pytest

from nudgebot.errors import NudgebotError
from nudgebot.experiments.task_gen import generate_task
from nudgebot.planner.backends.scripted import ScriptedBackend
from nudgebot.planner.conformal import AskConfig, shipped_calibration
from nudgebot.robot.reach import reachable
from nudgebot.scenario import PushRule
from nudgebot.session.config import SessionConfig
from nudgebot.session.events import EventLog
from nudgebot.sim.build import build_session
from nudgebot.sim.task_person import task_scenario
from nudgebot.task.actions import ActionDictionary, Verb

ASK = AskConfig(epsilon=0.2, wait_s=3.0)


def two_picks(seed: int):
    """A generated (random) layout and two picks of containers at least 25 cm apart in it."""
    task = generate_task(seed, 0)
    dictionary = ActionDictionary(task.scene, reachable=reachable)
    picks = [a for a in dictionary.semantic if a.verb is Verb.PICK]
    for i, a in enumerate(picks):
        for b in picks[i + 1:]:
            if np.linalg.norm(dictionary.to_ds(a).position - dictionary.to_ds(b).position) > 0.25:
                return task, dictionary, a, b
    pytest.skip("no two picks 25 cm apart in this layout")


def session_for(seed: int, push_to: str | None, ask: AskConfig | None = ASK):
    task, dictionary, top, other = two_picks(seed)
    # the scores make the prediction set {top, other}: p ≈ 0.52 and 0.48, every other option ≈ 0
    scores = {a.reply: -30.0 for a in dictionary.semantic}
    scores[top.reply], scores[other.reply] = 0.0, -0.1
    backend = ScriptedBackend([top.reply], repeat_last=True, scores=[scores])
    pushes = () if push_to is None else (PushRule(when=top, to=push_to, force_n=15.0, after_s=0.6),)
    scenario = replace(task_scenario(task, 30.0, seed), pushes=pushes)
    session = build_session(scenario, EventLog(None), backend=backend,
                            config=replace(SessionConfig(belief_worker=False), ask=ask))
    return session, top, other


def events(session, kind):
    return [e for e in session.events.events if e["type"] == kind]


def test_the_scores_give_two_candidates():
    q = shipped_calibration().q_hat(ASK.epsilon, hinted=False)
    assert 0.53 < q < 1.0  # the two options of p ≈ 0.52 and 0.48 are in, those of p ≈ 0 not


@pytest.mark.slow
@pytest.mark.parametrize("seed", [3, 11])
@pytest.mark.parametrize("which", ["top", "other"])
def test_a_nudge_toward_either_candidate_chooses_it(seed, which):
    _, _, top, other = two_picks(seed)
    wanted = top if which == "top" else other
    session, top, other = session_for(seed, wanted.item)
    session.run(12.0)
    asked = events(session, "asking")
    assert len(asked) >= 1 and set(asked[0]["candidates"]) == {top.text, other.text}
    answered = events(session, "asking_answered")
    assert answered and answered[0]["action"] == wanted.text
    assert not events(session, "asking_timed_out")
    started = events(session, "action_started")
    assert started and started[0]["action"] == wanted.text
    assert started[0]["t"] >= asked[0]["t"]   # the robot held until the person chose
    if wanted == other:   # the person's choice reaches the planner's memory as their correction of the top
        remembered = list(session.planner.memory)
        assert [(c.corrected_from.text, c.corrected_to.text) for c in remembered] == [(top.text, other.text)]


@pytest.mark.slow
def test_no_nudge_takes_the_top_one_after_the_wait():
    session, top, other = session_for(5, None)
    session.run(8.0)
    asked, timed_out = events(session, "asking"), events(session, "asking_timed_out")
    assert asked and timed_out and timed_out[0]["action"] == top.text
    assert timed_out[0]["t"] - asked[0]["t"] == pytest.approx(ASK.wait_s, abs=0.02)
    started = events(session, "action_started")
    assert started[0]["action"] == top.text and started[0]["t"] == pytest.approx(timed_out[0]["t"])
    # while it asked, nobody pushing, the arm held where it was
    t = session.trace.column("t")
    held = (t >= asked[0]["t"]) & (t < timed_out[0]["t"])
    hand = np.stack([session.trace.column(k) for k in ("ee_x", "ee_y", "ee_z")], axis=1)[held]
    assert held.sum() > 100 and np.ptp(hand, axis=0).max() < 0.01


def test_asking_off_acts_at_once():
    session, top, _ = session_for(5, None, ask=None)
    session.run(3.0)
    assert not events(session, "asking")
    assert events(session, "action_started")[0]["action"] == top.text


def test_bad_ask_config_in_the_session():
    with pytest.raises(NudgebotError, match="SessionConfig.ask"):
        SessionConfig(ask=0.1)


@pytest.mark.slow
def test_a_nudge_toward_none_of_the_candidates_ends_the_question_and_corrects_the_top_one():
    for seed in range(3, 40):
        task, dictionary, top, other = two_picks(seed)
        picks = [a for a in dictionary.semantic if a.verb is Verb.PICK and a not in (top, other)]
        far = [a for a in picks if min(np.linalg.norm(dictionary.to_ds(a).position - dictionary.to_ds(b).position)
                                       for b in (top, other)) > 0.25]
        if far:
            break
    else:
        pytest.skip("no layout with a third pick 25 cm from both")
    third = far[0]
    session, top, other = session_for(seed, third.item)
    session.run(25.0)
    asked, ended = events(session, "asking"), events(session, "asking_timed_out")
    assert asked and ended and ended[0]["action"] == top.text and "none of them" in ended[0]["reason"]
    assert ended[0]["t"] - asked[0]["t"] <= 2 * ASK.wait_s + 0.02   # the question is bounded
    assert not events(session, "asking_answered")
    corrections = session.corrections
    assert corrections and (corrections[0]["from"], corrections[0]["to"]) == (top.text, third.text)
