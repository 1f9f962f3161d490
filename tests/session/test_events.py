import json

import pytest

from nudgebot.errors import NudgebotError
from nudgebot.session.events import EventLog, EventWarning, read_events


def test_events_round_trip_and_are_flushed_as_written(tmp_path):
    path = tmp_path / "events.jsonl"
    log = EventLog(path)
    log.emit("action_started", 1.23456, action="place 'on the stove'", attractor=[0.1, 0.2, 0.3])
    # flushed before close: another reader sees it now
    assert json.loads(path.read_text().splitlines()[0])["type"] == "action_started"
    log.emit("session_ended", 2.0, value=float("nan"))
    log.close()
    events = list(read_events(path))
    assert [e["type"] for e in events] == ["action_started", "session_ended"]
    assert events[0]["t"] == 1.2346 and events[1]["value"] is None


def test_a_torn_last_line_is_skipped_with_a_warning(tmp_path):
    path = tmp_path / "events.jsonl"
    log = EventLog(path)
    for i in range(3):
        log.emit("planner_query", float(i))
    log.close()
    with path.open("a") as handle:
        handle.write('{"type": "action_sta')  # the process was killed mid-write
    with pytest.warns(EventWarning, match="torn last line"):
        events = list(read_events(path))
    assert len(events) == 3


def test_unknown_event_types_are_rejected(tmp_path):
    with pytest.raises(NudgebotError, match="unknown event type"):
        EventLog(None).emit("exploded", 0.0)
    with pytest.raises(NudgebotError, match="not found"):
        list(read_events(tmp_path / "missing.jsonl"))
