"""The JSON-lines history: durable appends, resume, torn and corrupt lines skipped with a warning."""

from __future__ import annotations

import json
import os

import pytest

from nudgebot.errors import NudgebotError
from nudgebot.planner.backends.scripted import ScriptedBackend
from nudgebot.planner.history import History, HistoryWarning, scrub
from nudgebot.planner.planner import Planner
from nudgebot.planner.prompts import PlannerState
from nudgebot.task.actions import SemanticAction
from nudgebot.task.scene import kitchen

SCENE = kitchen().with_holdings(robot="cooking pot")
STATE = PlannerState.from_scene(SCENE)
STOVE = SemanticAction.parse_text("place 'on the stove'")
COUNTER = SemanticAction.parse_text("place 'on the counter'")


def test_append_is_flushed_and_fsynced_before_returning(tmp_path, monkeypatch):
    path = tmp_path / "h.jsonl"
    history = History(path)
    seen_at_fsync = []
    real_fsync = os.fsync

    def watching_fsync(fd):
        seen_at_fsync.append(path.read_text())  # what another process could read right now
        real_fsync(fd)

    monkeypatch.setattr(os, "fsync", watching_fsync)
    history.append({"type": "interaction", "n": 1})
    assert seen_at_fsync == ['{"type": "interaction", "n": 1}\n']
    assert path.read_text() == '{"type": "interaction", "n": 1}\n'


def test_append_validation(tmp_path):
    history = History(tmp_path / "h.jsonl")
    with pytest.raises(NudgebotError, match="string 'type'"):
        history.append({"n": 1})
    with pytest.raises(NudgebotError, match="JSON"):
        history.append({"type": "x", "value": float("nan")})
    with pytest.raises(NudgebotError, match="JSON"):
        history.append({"type": "x", "value": object()})
    history.close()
    with pytest.raises(NudgebotError, match="closed"):
        history.append({"type": "x"})


def _session(path) -> Planner:
    planner = Planner(ScriptedBackend(["# Place ; on the counter &", "# Place ; on the stove &"]), scene=SCENE,
                      history=History(path))
    planner.decide(STATE)
    planner.record_correction(STATE, COUNTER, STOVE)
    planner.decide(PlannerState.from_scene(SCENE, correction=STOVE, executed=STOVE))
    planner.history.close()
    return planner


def test_resume_rebuilds_chat_and_memory(tmp_path):
    path = tmp_path / "h.jsonl"
    planner = _session(path)
    resumed = History.resume(path)
    assert resumed.chat == list(planner.chat)
    assert resumed.memory.lookup(STATE) == STOVE
    assert resumed.interaction_count == 2 and resumed.skipped == []


def test_torn_last_line_is_skipped_with_a_warning_and_sealed(tmp_path):
    path = tmp_path / "h.jsonl"
    _session(path)
    good = path.read_text()
    with path.open("a") as handle:
        handle.write('{"type": "interaction", "prompt": "In the prev')  # killed mid-write
    with pytest.warns(HistoryWarning, match="torn last line"):
        resumed = History.resume(path)
    assert resumed.interaction_count == 2 and len(resumed.skipped) == 1
    resumed.append({"type": "outcome", "situation": {}, "action": STOVE.text, "outcome": "succeeded"})
    resumed.close()
    lines = path.read_text().splitlines()
    assert lines[-1].startswith('{"type": "outcome"')  # the new record has its own line
    assert path.read_text().startswith(good)
    with pytest.warns(HistoryWarning, match="corrupt line"):  # the old torn line is now in the middle
        records, skipped = History.read(path)
    assert records[-1]["type"] == "outcome" and len(skipped) == 1


@pytest.mark.parametrize("bad", [b"{not json", b"[1, 2]", b'{"no_type": 1}', b"\xff\xfe garbage"])
def test_corrupt_middle_line_is_skipped_with_a_warning(tmp_path, bad):
    path = tmp_path / "h.jsonl"
    _session(path)
    lines = path.read_bytes().split(b"\n")
    lines.insert(2, bad)
    path.write_bytes(b"\n".join(lines))
    with pytest.warns(HistoryWarning, match="line 3: corrupt line"):
        resumed = History.resume(path)
    assert resumed.interaction_count == 2 and resumed.memory.lookup(STATE) == STOVE


def test_malformed_record_is_skipped_with_a_warning(tmp_path):
    path = tmp_path / "h.jsonl"
    path.write_text(json.dumps({"type": "correction", "situation": "oops"}) + "\n"
                    + json.dumps({"type": "interaction", "messages": [{"role": "robot"}]}) + "\n")
    with pytest.warns(HistoryWarning, match="malformed"):
        resumed = History.resume(path)
    assert len(resumed.skipped) == 2 and resumed.chat == [] and len(resumed.memory) == 0


def test_resume_of_a_missing_file_names_what_was_expected(tmp_path):
    with pytest.raises(NudgebotError, match="file not found"):
        History.resume(tmp_path / "none.jsonl")


def test_history_creates_parent_directories(tmp_path):
    path = tmp_path / "runs" / "today" / "h.jsonl"
    with History(path) as history:
        history.append({"type": "session"})
    assert path.exists()


def test_scrub_redacts_by_key_and_by_value():
    cleaned = scrub({"api_key": "abc", "nested": [{"Authorization": "x"}], "text": "use sk-ABCDEFGHIJKLMNOPQRST now",
                     "completion_tokens": 5, "token": "t"})
    assert cleaned == {"api_key": "[redacted]", "nested": [{"Authorization": "[redacted]"}],
                       "text": "use [redacted] now", "completion_tokens": 5, "token": "[redacted]"}


# a history as sessions wrote it before the situation held where things stand and outcomes said
# whether the person let the action run: one correction, one succeeded outcome
OLD_FORMAT = [
    {"type": "session", "backend": "scripted", "memory_mode": "hint", "max_retries": 2, "max_interactions": 30,
     "system": "…", "time": 1.0},
    {"type": "interaction", "index": 0, "backend": "scripted", "memory_mode": "hint", "source": "llm",
     "hinted": False, "state": {"robot_holding": "cooking pot", "human_holding": None, "robot_approaching": None,
                                "human_approaching": None, "last_action": "pick 'cooking pot'",
                                "last_outcome": "succeeded", "correction": None, "executed": None,
                                "valid_actions": ["place 'on the stove'", "place 'on the counter'"]},
     "prompt": "…", "messages": [{"role": "user", "content": "…"},
                                 {"role": "assistant", "content": "# Place ; on the counter &"}],
     "reply": "# Place ; on the counter &", "action": "place 'on the counter'", "attempts": [], "error": None,
     "meta": {}, "latency_s": 0.1, "time": 2.0},
    {"type": "correction", "situation": {"robot_holding": "cooking pot", "human_holding": None,
                                         "human_approaching": None, "last_action": "pick 'cooking pot'",
                                         "last_outcome": "succeeded"},
     "corrected_from": "place 'on the counter'", "corrected_to": "place 'on the stove'", "state": {}, "time": 3.0},
    {"type": "outcome", "situation": {"robot_holding": "cooking pot", "human_holding": None,
                                      "human_approaching": None, "last_action": "pick 'cooking pot'",
                                      "last_outcome": "succeeded"},
     "action": "place 'on the stove'", "outcome": "succeeded", "time": 4.0},
]


def test_a_history_of_the_older_form_resumes_and_its_correction_fits_wherever_things_stand(tmp_path):
    from nudgebot.task.state import scene_after

    path = tmp_path / "old.jsonl"
    path.write_text("".join(json.dumps(r) + "\n" for r in OLD_FORMAT))
    picked = SemanticAction.parse_text("pick 'cooking pot'")
    after_pick = PlannerState.from_scene(scene_after(kitchen(), picked), last_action=picked, last_outcome="succeeded")
    assert after_pick.placements  # the state now says where things stand; the old record does not
    with History.resume(path) as resumed:
        assert resumed.skipped == [] and resumed.interaction_count == 1
        assert len(resumed.memory) == 1 and not list(resumed.memory)[0].accepted
        assert resumed.memory.lookup(after_pick) == STOVE
        # on a resumed history, the new records carry placements and accepted
        planner = Planner(ScriptedBackend(["# Place ; on the stove &"]), memory_mode="hint", scene=kitchen(),
                          history=resumed)
        decision = planner.decide(after_pick)
        assert decision.hinted and STOVE.reply in decision.prompt
        planner.record_outcome(after_pick, STOVE, "succeeded", accepted=True)
    records = [json.loads(line) for line in path.read_text().splitlines()]
    assert records[-1]["accepted"] is True and "cooking pot" not in records[-1]["situation"]["placements"]
    again = History.resume(path)
    assert [c.accepted for c in again.memory] == [False, True]
    again.close()
