"""Headless scenario runs with short simulated times: the loop's behaviour end to end."""

import time

import numpy as np
import pytest

from nudgebot.planner.backends.scripted import ScriptedBackend
from nudgebot.scenario import scenario_from_mapping
from nudgebot.session.config import SessionConfig
from nudgebot.session.events import EventLog
from nudgebot.sim.build import build_session

# the belief filter in a worker process (the default) and inside the control loop; the quick run
# takes the in-loop filter only (tests/belief/test_worker.py checks the worker gives its numbers)
BELIEF_PLACES = pytest.mark.parametrize("belief_worker", [pytest.param(True, marks=pytest.mark.slow), False],
                                        ids=["worker", "in-loop"])


def build(mapping, **kwargs):
    return build_session(scenario_from_mapping({"scene": "kitchen", **mapping}, name="test"), EventLog(None), **kwargs)


def run(mapping, seconds, **kwargs):
    session = build(mapping, **kwargs)
    session.run(seconds, until_idle=True)
    return session


def types(session):
    return [e["type"] for e in session.events.events]


@BELIEF_PLACES
def test_no_push_no_correction_and_planned_actions_complete(belief_worker):
    session = run({"planner": {"backend": "scripted", "replies": ["# Pick ; cooking pot &", "# Place ; on the stove &"]}},
                  40.0, config=SessionConfig(belief_worker=belief_worker))
    assert session.corrections == []
    assert [a["action"] for a in session.actions] == ["pick 'cooking pot'", "place 'on the stove'"]
    assert all(a["outcome"] == "succeeded" for a in session.actions)
    # pick then place moved the object: the pot now stands on the stove
    np.testing.assert_allclose(session.world.positions["cooking pot"], session.world.positions["on the stove"])
    assert session.world.robot_holding is None
    assert "object_attached" in types(session) and "object_released" in types(session)


@BELIEF_PLACES
def test_push_corrects_to_the_intended_object(belief_worker):
    session = run({"robot": {"holding": "cooking pot"},
                   "planner": {"backend": "scripted", "replies": ["# Place ; on the counter &"]},
                   "human": {"push": [{"when": "place 'on the counter'", "to": "on the stove", "force_n": 15.0,
                                       "after_s": 0.5}]}}, 20.0, config=SessionConfig(belief_worker=belief_worker))
    assert len(session.corrections) == 1
    correction = session.corrections[0]
    assert (correction["from"], correction["to"]) == ("place 'on the counter'", "place 'on the stove'")
    assert correction["peak_force_n"] <= 15.0 + 1e-9
    assert session.actions[-1]["action"] == "place 'on the stove'"
    assert session.actions[-1]["corrected_from"] == "place 'on the counter'"
    stove = session.scenario.scene["on the stove"].position_array
    np.testing.assert_allclose(session.world.positions["cooking pot"], stove)
    # the posterior mass on the stove passed 0.5 within 1 s of the push
    trace = session.trace
    t, stove_mass = trace.column("t"), trace.mass[:, trace.objects.index("on the stove")]
    push = session.pushes[0].t_start
    assert stove_mass[(t > push) & (t < push + 1.0)].max() > 0.5


@BELIEF_PLACES
def test_bump_gives_no_correction_and_the_action_completes(belief_worker):
    session = run({"robot": {"holding": "cooking pot"},
                   "planner": {"backend": "scripted", "replies": ["# Place ; on the counter &"]},
                   "human": {"push": [{"when": "place 'on the counter'", "to": "on the stove", "force_n": 15.0,
                                       "after_s": 1.001, "duration_s": 0.15}]}},  # off the 100 Hz grid
                  25.0, config=SessionConfig(belief_worker=belief_worker))
    assert session.pushes and session.pushes[0].bump
    assert session.corrections == []
    # the log reads in time order: the push, then the watch noticing it, then its dismissal
    watched = [e for e in session.events.events if e["type"].startswith(("push_", "correction_"))]
    assert [e["type"] for e in watched] == ["push_started", "correction_started", "push_ended", "correction_dismissed"]
    assert [e["t"] for e in watched] == sorted(e["t"] for e in watched)
    assert [a["action"] for a in session.actions] == ["place 'on the counter'"]
    assert session.actions[0]["outcome"] == "succeeded"
    np.testing.assert_allclose(session.world.positions["cooking pot"],
                               session.scenario.scene["on the counter"].position_array)


def test_planner_that_fails_leaves_the_robot_holding_still():
    session = run({"planner": {"backend": "scripted", "replies": ["# Juggle ; cooking pot &"] * 3}}, 3.0)
    assert session.actions == []
    assert "reply_rejected" in types(session) and "hold" in types(session)
    assert np.linalg.norm(session.robot.read().ee_twist[:3]) < 1e-3


@pytest.mark.slow
def test_an_action_already_done_is_not_offered_again():
    # after moving over the sink the arm is at that attractor: offering it again would be a no-op
    replies = ["# Move ; in the sink &", "# Move ; in the sink &", "# Move ; on the stove &"]
    session = run({"planner": {"backend": "scripted", "replies": replies}}, 30.0)
    requests = session.planner.backend.requests
    first, second = requests[0].choices, requests[1].choices
    assert "# Move ; in the sink &" in first and "# Move ; in the sink &" not in second
    assert set(second) == set(first) - {"# Move ; in the sink &"}
    # the repeated reply was rejected as not available, the retry was taken
    assert [a["action"] for a in session.actions] == ["move 'in the sink'", "move 'on the stove'"]


class _Prefetching(ScriptedBackend):
    """The scripted backend with a prefetch that does nothing: a session prefetches for it."""

    def prefetch(self, request):
        pass


def _watch_planner(session):
    """The states the session prefetches for, and the states it then asks about."""
    prefetched, asked = [], []
    planner = session.planner
    prefetch, decide = planner.prefetch, planner.decide
    planner.prefetch = lambda state: (prefetched.append(state), prefetch(state))[1]
    planner.decide = lambda state: (asked.append(state), decide(state))[1]
    return prefetched, asked


@pytest.mark.slow
def test_the_state_prefetched_during_an_action_is_the_one_asked_when_it_succeeds():
    session = build({}, backend=_Prefetching(["# Pick ; cooking pot &", "# Place ; on the stove &"]))
    prefetched, asked = _watch_planner(session)
    session.run(40.0, until_idle=True)
    assert [a["outcome"] for a in session.actions] == ["succeeded", "succeeded"]
    # one prefetch per action (no correction, the hand never moves), each the next query's state
    assert len(prefetched) == 2 and len(asked) == 3
    assert prefetched == asked[1:]
    assert asked[1].robot_holding == "cooking pot" and asked[2].robot_holding is None


@pytest.mark.slow
def test_after_a_correction_the_prefetched_state_reports_it():
    session = build({"robot": {"holding": "cooking pot"},
                     "human": {"push": [{"when": "place 'on the counter'", "to": "on the stove", "force_n": 15.0,
                                         "after_s": 0.5}]}}, backend=_Prefetching(["# Place ; on the counter &"]))
    prefetched, asked = _watch_planner(session)
    session.run(20.0, until_idle=True)
    assert len(session.corrections) == 1
    assert prefetched[-1] == asked[-1]
    assert asked[-1].correction is not None and asked[-1].correction.text == "place 'on the stove'"
    assert prefetched[0].correction is None  # before the push, success as planned was expected


@pytest.mark.slow
def test_prefetches_when_the_person_approaches_something_keep_the_next_state_and_name_the_approach():
    session = build({"human": {"hand": [{"at_s": 0.0, "toward": "beans"}]}},
                    backend=_Prefetching(["# Pick ; cooking pot &"]))
    prefetched, asked = _watch_planner(session)
    session.run(40.0, until_idle=True)
    assert [a["outcome"] for a in session.actions] == ["succeeded"]
    assert len(prefetched) >= 2  # the action's start, then the approach seen
    assert {p.valid_actions for p in prefetched} == {asked[1].valid_actions}
    assert prefetched[-1].human_approaching == "beans" and prefetched[-1] == asked[1]


@pytest.mark.slow
def test_no_prefetch_for_a_backend_that_does_nothing_with_it():
    session = build({"planner": {"backend": "scripted", "replies": ["# Pick ; cooking pot &"]},
                     "human": {"hand": [{"at_s": 0.0, "toward": "beans"}]}})
    prefetched, asked = _watch_planner(session)
    session.run(40.0, until_idle=True)
    assert [a["outcome"] for a in session.actions] == ["succeeded"] and len(asked) == 2
    assert prefetched == [] and session.expected_next_state is None


@pytest.mark.slow
def test_a_scripted_run_is_the_same_every_time():
    """The scripted backend answers inside the loop, in sim time: runs with one seed agree exactly, however
    long its replies take on the wall clock (here 30 ms each, which a planner thread would let pass)."""
    class SlowScripted(ScriptedBackend):
        def complete(self, request):
            time.sleep(0.03)
            return super().complete(request)

    scenario = {"robot": {"holding": "cooking pot"},
                "human": {"push": [{"when": "place 'on the counter'", "to": "on the stove", "force_n": 15.0,
                                    "after_s": 0.5}]}}
    first, second = (run(scenario, 5.0, seed=3, backend=SlowScripted(["# Place ; on the counter &"]))
                     for _ in range(2))
    assert first.corrections and first.corrections == second.corrections
    assert first.actions == second.actions
    assert np.array_equal(first.robot.read().ee_position, second.robot.read().ee_position)
    started = [e for e in first.events.events if e["type"] == "action_started"]
    assert started[0]["t"] == SessionConfig().contact.tare_s  # the first action waits for the force estimate's tare
