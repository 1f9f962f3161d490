"""Fuzzing the history loader: random bytes and mutated records of a real planner's history resume or
are one NudgebotError line naming the file, never another exception; a bad line is skipped."""

from __future__ import annotations

import json
import tempfile
import warnings
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import nudgebot.planner.history as history_module
from file_fuzz import check_loader, json_value, mutated, raw_variants
from nudgebot.errors import NudgebotError
from nudgebot.planner.backends.scripted import ScriptedBackend
from nudgebot.planner.history import History, HistoryWarning
from nudgebot.planner.planner import Planner
from nudgebot.planner.prompts import PlannerState
from nudgebot.task.actions import SemanticAction
from nudgebot.task.scene import kitchen

FOLDER = Path(tempfile.mkdtemp(prefix="nudgebot-history-fuzz-"))
FUZZ = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _records() -> list[dict]:
    """The records a planner writes: the session, interactions, a correction, an outcome."""
    scene = kitchen().with_holdings(robot="cooking pot")
    state = PlannerState.from_scene(scene)
    stove, counter = (SemanticAction.parse_text(t) for t in ("place 'on the stove'", "place 'on the counter'"))
    path = FOLDER / "real.jsonl"
    planner = Planner(ScriptedBackend(["# Place ; on the counter &", "# Place ; on the stove &"]), scene=scene,
                      history=History(path))
    planner.decide(state)
    planner.record_correction(state, counter, stove)
    planner.decide(PlannerState.from_scene(scene, correction=stove, executed=stove))
    planner.record_outcome(state, stove, "failed")
    planner.history.close()
    return [json.loads(line) for line in path.read_text().splitlines()]


RECORDS = _records()
TEXT = "".join(json.dumps(r) + "\n" for r in RECORDS)


def _lines(records: list) -> bytes:
    return "".join(json_value(record) + "\n" for record in records).encode()


def _resume(path: Path) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HistoryWarning)
        History.resume(path).close()


def test_the_real_history_resumes_whole():
    path = FOLDER / "whole.jsonl"
    path.write_text(TEXT)
    history = History.resume(path)
    history.close()
    assert history.skipped == [] and history.interaction_count == 2 and len(RECORDS) == 5


@FUZZ
@given(raw_variants([TEXT]))
def test_fuzz_history_bytes(data):
    check_loader("history (bytes)", _resume, FOLDER / "h.jsonl", data)


@FUZZ
@given(mutated([{"records": RECORDS}]), st.booleans())
def test_fuzz_history_mutations(document, torn):
    records = document.get("records")
    data = _lines(records if isinstance(records, list) else [document])
    if torn:
        data = data[:-7]
    check_loader("history (mutated)", _resume, FOLDER / "h.jsonl", data)


def test_a_line_nested_too_deep_is_skipped_not_a_crash():
    path = FOLDER / "deep.jsonl"
    path.write_text(TEXT + '{"type": "outcome", "x": ' + "[" * 100_000 + "]" * 100_000 + "}\n")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", HistoryWarning)
        history = History.resume(path)
    history.close()
    assert [line for line, _ in history.skipped] == [6] and "nested too deep" in history.skipped[0][1]
    assert history.interaction_count == 2 and any("line 6" in str(w.message) for w in caught)


def test_a_history_that_is_a_folder_missing_or_too_large_is_one_line_naming_it(monkeypatch):
    for path, match in ((FOLDER, "is a folder"), (FOLDER / "none.jsonl", "file not found")):
        with pytest.raises(NudgebotError, match=f"^{path}: {match}; expected a history.jsonl written by a session"):
            History.read(path)
    big = FOLDER / "big.jsonl"
    big.write_text(TEXT * 3)
    monkeypatch.setattr(history_module, "MAX_JSON_LINES_BYTES", len(TEXT) * 2)
    with pytest.raises(NudgebotError, match=f"^{big}: larger than"):
        History.read(big)
