"""Typed session events, written as JSON lines and read back tolerantly.

Every event has a ``type`` (one of :data:`EVENT_TYPES`) and ``t`` (sim time, s);
the rest is per type. Lines are flushed as they are written, so a killed
process leaves at worst one torn last line, which :func:`read_events` skips
with a warning.
"""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path
from typing import Any, Callable, Iterator

from nudgebot.errors import NudgebotError

EVENT_TYPES = frozenset({
    "session_started", "session_ended",
    "planner_query", "planner_reply", "reply_rejected", "planner_error", "hold",
    "action_started", "action_completed", "action_failed", "action_stalled",
    "contact_tared", "correction_started", "correction_detected", "correction_dismissed",
    "push_started", "push_ended",
    "object_attached", "object_released", "co_carry_started", "co_carry_lead", "co_carry_ended",
    "human_intent", "asking", "asking_answered", "asking_timed_out",
})


class EventWarning(UserWarning):
    """A line of an events file could not be read and was skipped."""


def _json_value(value: Any) -> Any:
    """Plain JSON: numpy scalars and arrays to Python, non-finite floats to None."""
    if hasattr(value, "tolist"):
        value = value.tolist()
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): _json_value(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_value(v) for v in value]
    if hasattr(value, "text") and not isinstance(value, str):  # SemanticAction
        return value.text
    return value


class EventLog:
    """Append-only JSON-lines writer; also forwards every event to listeners (viewer, terminal)."""

    def __init__(self, path: str | Path | None) -> None:
        self.path = Path(path) if path is not None else None
        self._file = None
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = self.path.open("a", encoding="utf-8")
        self.listeners: list[Callable[[dict], None]] = []
        self.events: list[dict] = []

    def emit(self, type_: str, t: float, **fields: Any) -> dict:
        if type_ not in EVENT_TYPES:
            raise NudgebotError(f"unknown event type {type_!r}; expected one of {sorted(EVENT_TYPES)}")
        event = {"type": type_, "t": round(float(t), 4), **{k: _json_value(v) for k, v in fields.items()}}
        if self._file is not None:
            self._file.write(json.dumps(event) + "\n")
            self._file.flush()
        self.events.append(event)
        for listener in self.listeners:
            listener(event)
        return event

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


def read_events(path: str | Path) -> Iterator[dict]:
    """Yield the events of a JSON-lines file, skipping (with a warning) lines that do not parse."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except FileNotFoundError:
        raise NudgebotError(f"{path}: events file not found") from None
    lines = text.split("\n")
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            event = json.loads(line)
            if not isinstance(event, dict) or "type" not in event:
                raise ValueError("not an event object")
        except ValueError:
            torn = number == len(lines)  # no newline after it: the writer was stopped mid-line
            warnings.warn(f"{path}:{number}: skipped {'a torn last' if torn else 'an unreadable'} line",
                          EventWarning, stacklevel=2)
            continue
        yield event
