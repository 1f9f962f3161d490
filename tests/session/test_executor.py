"""The action executor's lifecycle, seen in the events of generated runs, and the loop's rate table."""

import numpy as np
import pytest

from nudgebot.scenario import scenario_from_mapping
from nudgebot.session.config import SessionConfig
from nudgebot.session.events import EventLog
from nudgebot.session.session import RATES, Periods
from nudgebot.sim.build import build_session
from nudgebot.task.scene import kitchen

LIFECYCLE = {"action_started", "correction_started", "correction_detected", "correction_dismissed",
             "action_completed", "action_failed"}


def lifecycle_is_well_formed(events: list[dict]) -> list[str]:
    """Each action starts, may be interrupted by interactions (each started, then detected or dismissed),
    and ends once, completed or failed, before the next starts."""
    running, interacting, ended = False, False, []
    for e in (e for e in events if e["type"] in LIFECYCLE):
        kind = e["type"]
        if kind == "action_started":
            assert not running, events
            running = True
        elif kind == "correction_started":
            assert running and not interacting, events
            interacting = True
        elif kind in ("correction_detected", "correction_dismissed"):
            assert running and interacting, events
            interacting = False
        else:
            assert running, events
            running, interacting = False, False
            ended.append(e["action"])
    return ended


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_generated_runs_follow_the_lifecycle_and_record_what_the_events_say(seed):
    rng = np.random.default_rng(seed)
    others = [o.name for o in kitchen().objects if o.name not in ("cooking pot", "on the counter")]
    push = {"when": "place 'on the counter'", "to": others[rng.integers(len(others))],
            "force_n": float(rng.uniform(8.0, 20.0)), "after_s": float(rng.uniform(0.3, 1.5))}
    if rng.random() < 0.5:
        push["duration_s"] = float(rng.uniform(0.05, 0.25))  # a bump
    scenario = scenario_from_mapping({
        "scene": "kitchen",
        "planner": {"backend": "scripted", "replies": ["# Pick ; cooking pot &", "# Place ; on the counter &"]},
        "human": {"push": [push]}}, name=f"gen-{seed}")
    events = EventLog(None)
    session = build_session(scenario, events, config=SessionConfig(belief_worker=False), seed=seed)
    session.run(35.0, until_idle=True)
    session.close()
    ended = lifecycle_is_well_formed(events.events)
    assert ended == [a["action"] for a in session.actions]
    assert len(session.corrections) == sum(e["type"] == "correction_detected" for e in events.events)
    # the harness's pushes are the ones the events report, each logged once
    assert len(session.pushes) == sum(e["type"] == "push_started" for e in events.events) >= 1


def test_the_trace_is_written_at_its_rate_in_the_table():
    config = SessionConfig(belief_worker=False, record_hz=50.0)
    session = build_session(scenario_from_mapping({"scene": "kitchen", "planner": {"backend": "scripted",
                                                   "replies": ["# Move ; cooking pot &"]}}, name="rates"),
                            EventLog(None), config=config)
    session.run(1.0)
    session.close()
    assert set(RATES.values()) <= set(SessionConfig.__dataclass_fields__) and tuple(RATES) == Periods._fields
    t = session.trace.column("t")
    assert len(t) == 50 and np.allclose(np.diff(t), 1.0 / 50.0)
