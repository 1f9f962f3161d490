"""The per-session interaction history: one JSON object per line, durable before the robot acts.

Record types written by the planner (every record has ``"type"``):

- ``interaction``: state, prompt, the chat messages the interaction added, reply,
  parsed action or rejection, attempts, error, source;
- ``correction``: situation, corrected_from, corrected_to (the correction memory), the state;
- ``outcome``: the action, its situation and ``succeeded`` / ``failed``.

A situation is holdings, approach, and the last action and its outcome (docs/history.md; the
older form without the last two is read too).

:meth:`History.append` writes, flushes and fsyncs before it returns, so a record
the robot acted on survives a crash. :meth:`History.resume` rebuilds the chat
and the correction memory; a torn last line (the process died mid-write) or a
corrupt line anywhere is skipped with a :class:`HistoryWarning`, never a crash.
"""

from __future__ import annotations

import json
import os
import re
import threading
import warnings
from pathlib import Path
from typing import Any, Mapping

from nudgebot.errors import NudgebotError
from nudgebot.files import MAX_JSON_LINES_BYTES, check_nesting, read_user_file, shown
from nudgebot.planner.memory import CorrectionMemory

HISTORY_FILE = "a history.jsonl written by a session (docs/history.md)"

# Keys whose values are secrets wherever they appear in a record (backend meta included).
_SECRET_KEY = re.compile(r"(api[_-]?key|secret|password|passwd|authorization|bearer|credential|^token$|^key$|access[_-]?token)",
                         re.IGNORECASE)
# Values that look like keys even under an innocent name: OpenAI-style "sk-…", "Bearer …".
_SECRET_VALUE = re.compile(r"\b(sk-[A-Za-z0-9_-]{12,}|Bearer\s+[A-Za-z0-9._~+/=-]{12,})")
REDACTED = "[redacted]"


class HistoryWarning(UserWarning):
    """A history line was skipped while resuming."""


def scrub(value: Any) -> Any:
    """A copy of a JSON-ready value with secrets redacted (by key name and by value shape)."""
    if isinstance(value, Mapping):
        return {str(k): (REDACTED if _SECRET_KEY.search(str(k)) else scrub(v)) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [scrub(v) for v in value]
    if isinstance(value, str):
        return _SECRET_VALUE.sub(REDACTED, value)
    return value


def _valid_messages(raw: Any) -> tuple[dict, ...]:
    if not isinstance(raw, list):
        raise NudgebotError("interaction record: messages expected a list")
    messages = []
    for message in raw:
        if (not isinstance(message, Mapping) or message.get("role") not in ("user", "assistant")
                or not isinstance(message.get("content"), str)):
            raise NudgebotError("interaction record: each message expected {role: user|assistant, content: str}")
        messages.append({"role": message["role"], "content": message["content"]})
    return tuple(messages)


class History:
    """An append-only JSON-lines file of one session's interactions.

    After :meth:`resume`, ``chat`` holds the chat messages of every interaction in the
    file (one tuple per interaction, oldest first), ``memory`` the correction memory,
    ``records`` every readable record and ``skipped`` the (line number, reason) of each
    skipped line. Those describe the file as read; :meth:`append` does not update them.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.chat: list[tuple[dict, ...]] = []
        self.memory = CorrectionMemory()
        self.records: list[dict] = []
        self.skipped: list[tuple[int, str]] = []
        self._lock = threading.Lock()  # one whole line per append, whichever thread writes
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            torn = self._ends_without_newline()
            self._file = self.path.open("a", encoding="utf-8")
            if torn:
                # Seal a torn last line so the next record starts on its own line.
                self._file.write("\n")
                self._sync()
        except OSError as error:
            raise NudgebotError(f"history {self.path}: cannot open for appending: {error.strerror}") from None

    def _ends_without_newline(self) -> bool:
        if not self.path.exists() or self.path.stat().st_size == 0:
            return False
        with self.path.open("rb") as handle:
            handle.seek(-1, os.SEEK_END)
            return handle.read(1) != b"\n"

    def _sync(self) -> None:
        self._file.flush()
        os.fsync(self._file.fileno())

    @property
    def interaction_count(self) -> int:
        """Interaction records read by :meth:`resume`."""
        return sum(1 for r in self.records if r.get("type") == "interaction")

    def append(self, record: Mapping[str, Any]) -> None:
        """Write one record as a line; returns only once it is flushed and fsync'd."""
        if not isinstance(record, Mapping) or not isinstance(record.get("type"), str):
            raise NudgebotError("history record: expected a mapping with a string 'type'")
        try:
            line = json.dumps(scrub(record), ensure_ascii=False, allow_nan=False)
        except (TypeError, ValueError) as error:
            raise NudgebotError(f"history record: not JSON-serialisable: {error}") from None
        with self._lock:
            if self._file.closed:
                raise NudgebotError(f"history {self.path}: already closed")
            try:
                self._file.write(line + "\n")
                self._sync()
            except OSError as error:
                raise NudgebotError(f"history {self.path}: write failed: {error.strerror}") from None

    def close(self) -> None:
        with self._lock:
            if not self._file.closed:
                self._file.close()

    def __enter__(self) -> "History":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"History({str(self.path)!r})"

    @staticmethod
    def read(path: str | Path) -> tuple[list[dict], list[tuple[int, str]]]:
        """Every readable record of a history file and the (line, reason) of each skipped line.

        Warns (:class:`HistoryWarning`) once per skipped line.
        """
        path = Path(path)
        data = read_user_file(path, HISTORY_FILE, max_bytes=MAX_JSON_LINES_BYTES, allow_empty=True)
        where = f"history {shown(path)}"
        lines = data.split(b"\n")
        torn_last = not data.endswith(b"\n")
        if not torn_last:
            lines = lines[:-1]  # the empty piece after the final newline
        records: list[dict] = []
        skipped: list[tuple[int, str]] = []
        for number, raw in enumerate(lines, start=1):
            if not raw.strip():
                continue  # the blank line that seals an earlier torn line
            try:
                record = json.loads(raw.decode("utf-8"))
                if not isinstance(record, dict) or not isinstance(record.get("type"), str):
                    raise ValueError("expected a JSON object with a string 'type'")
                check_nesting(record, "the record", "a record")
            except (UnicodeDecodeError, ValueError, RecursionError, NudgebotError) as error:
                last = number == len(lines) and torn_last
                why = "nested too deep" if isinstance(error, RecursionError) else shown(error)
                reason = (f"torn last line (the process stopped mid-write?): {why}" if last
                          else f"corrupt line: {why}")
                skipped.append((number, reason))
                warnings.warn(f"{where}: skipped line {number}: {reason}", HistoryWarning, stacklevel=3)
                continue
            records.append(record)
        return records, skipped

    @classmethod
    def resume(cls, path: str | Path) -> "History":
        """Open an existing history for appending, with its chat and correction memory rebuilt."""
        records, skipped = cls.read(path)
        history = cls(path)
        history.skipped = skipped
        for record in records:
            try:
                if record["type"] == "interaction":
                    messages = _valid_messages(record.get("messages", []))
                    history.records.append(record)
                    if messages:
                        history.chat.append(messages)
                    continue
                history.memory.apply_record(record)
            except NudgebotError as error:
                skipped.append((-1, f"malformed {shown(record['type'])} record: {error}"))
                warnings.warn(f"history {shown(history.path)}: skipped a malformed {shown(record['type'])} record: "
                              f"{error}",
                              HistoryWarning, stacklevel=2)
                continue
            history.records.append(record)
        return history
