"""Correction memory: what the person pushed the robot to, in which situation.

The paper keeps corrections only as interaction history and names retrieval as
future work (§V). This memory is that retrieval: a correction is stored under
the semantic situation it happened in — what the robot holds, what the human
holds, what the human approaches — and the planner action that was corrected,
and maps to the action the person pushed the robot to. The action done just
before (``after``) is kept too: a task can come back to the same holdings at
two different steps, and a correction made after the same previous action is
preferred. The newest correction of a key wins. A remembered action that then
fails in its situation is forgotten, so a planner that follows memory cannot
loop on it.

The memory persists as records in the session history (``"correction"`` and
``"outcome"`` lines) and is rebuilt from them with :meth:`CorrectionMemory.apply_record`.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Any, Iterator, Mapping, NamedTuple

from nudgebot.actions import SemanticAction
from nudgebot.errors import NudgebotError
from nudgebot.planner.prompts import PlannerState, situation_text


class Situation(NamedTuple):
    """The part of a state a correction is remembered under (names or None)."""

    robot_holding: str | None
    human_holding: str | None
    human_approaching: str | None

    @classmethod
    def of(cls, state: PlannerState) -> "Situation":
        if not isinstance(state, PlannerState):
            raise NudgebotError(f"correction memory: expected a PlannerState, got {type(state).__name__}")
        return cls(state.robot_holding, state.human_holding, state.human_approaching)

    @property
    def text(self) -> str:
        return situation_text(*self)


@dataclass(frozen=True)
class Correction:
    """One remembered correction: in ``situation``, ``corrected_from`` (None = unknown) became ``corrected_to``."""

    situation: Situation
    corrected_from: SemanticAction | None
    corrected_to: SemanticAction
    after: SemanticAction | None = None   # the state's last action when it happened

    def to_record(self) -> dict[str, Any]:
        return {"situation": dict(self.situation._asdict()),
                "corrected_from": None if self.corrected_from is None else self.corrected_from.text,
                "corrected_to": self.corrected_to.text,
                "after": None if self.after is None else self.after.text}

    @classmethod
    def from_record(cls, record: Mapping[str, Any]) -> "Correction":
        situation = _situation_from(record.get("situation"))
        to = _action_from(record.get("corrected_to"), "corrected_to")
        if to is None:
            raise NudgebotError("correction record: corrected_to expected an action, got null")
        return cls(situation, _action_from(record.get("corrected_from"), "corrected_from"), to,
                   _action_from(record.get("after"), "after"))


def _situation_from(raw: Any) -> Situation:
    if not isinstance(raw, Mapping):
        raise NudgebotError("record: situation expected an object with robot_holding, human_holding, human_approaching")
    values = []
    for name in Situation._fields:
        value = raw.get(name)
        if value is not None and not isinstance(value, str):
            raise NudgebotError(f"record: situation.{name} expected a name or null, got {value!r}")
        values.append(value)
    return Situation(*values)


def _action_from(raw: Any, what: str) -> SemanticAction | None:
    if raw is None:
        return None
    if not isinstance(raw, str):
        raise NudgebotError(f"record: {what} expected an action like \"place 'on the stove'\", got {raw!r}")
    return SemanticAction.parse_text(raw)


class CorrectionMemory:
    """Situation (+ corrected planner action) → the action the person corrected it to.

    Thread-safe: the session records corrections while the planner may be deciding.
    """

    def __init__(self, corrections: tuple[Correction, ...] | list[Correction] = ()) -> None:
        self._lock = threading.RLock()
        # Insertion order is recency order: remembering again moves a key to the end.
        self._entries: dict[tuple[Situation, SemanticAction | None, SemanticAction | None], Correction] = {}
        for correction in corrections:
            self._put(correction)

    def _put(self, correction: Correction) -> None:
        if not isinstance(correction, Correction):
            raise NudgebotError(f"correction memory: expected a Correction, got {type(correction).__name__}")
        key = (correction.situation, correction.corrected_from, correction.after)
        with self._lock:
            self._entries.pop(key, None)
            self._entries[key] = correction

    def remember(self, state: PlannerState, corrected_from: SemanticAction | None,
                 corrected_to: SemanticAction) -> Correction:
        """Store that in ``state``'s situation the person corrected ``corrected_from`` to ``corrected_to``."""
        if not isinstance(corrected_to, SemanticAction):
            raise NudgebotError(f"correction memory: corrected_to expected a SemanticAction, "
                                f"got {type(corrected_to).__name__}")
        if corrected_from is not None and not isinstance(corrected_from, SemanticAction):
            raise NudgebotError(f"correction memory: corrected_from expected a SemanticAction or None, "
                                f"got {type(corrected_from).__name__}")
        if corrected_from == corrected_to:
            raise NudgebotError(f"correction memory: {corrected_to.text} was corrected to itself; "
                                "expected a different action")
        correction = Correction(Situation.of(state), corrected_from, corrected_to, state.last_action)
        self._put(correction)
        return correction

    def forget(self, state: PlannerState, action: SemanticAction) -> int:
        """Drop the corrections to ``action`` in ``state``'s situation; returns how many."""
        return self._drop(Situation.of(state), action)

    def _drop(self, situation: Situation, action: SemanticAction) -> int:
        with self._lock:
            keys = [k for k, c in self._entries.items() if c.situation == situation and c.corrected_to == action]
            for key in keys:
                del self._entries[key]
        return len(keys)

    def entry(self, state: PlannerState, proposed: SemanticAction | None = None) -> Correction | None:
        """The newest correction for ``state``'s situation whose action is valid in ``state``,
        preferring one made after the same previous action as ``state``'s.

        With ``proposed``, only a correction of exactly that planner action counts.
        """
        situation = Situation.of(state)
        valid = set(state.valid_actions)
        with self._lock:
            candidates = [c for c in reversed(self._entries.values())
                          if c.situation == situation and c.corrected_to in valid
                          and (proposed is None or c.corrected_from == proposed)]
        for correction in candidates:
            if correction.after == state.last_action:
                return correction
        return candidates[0] if candidates else None

    def lookup(self, state: PlannerState, proposed: SemanticAction | None = None) -> SemanticAction | None:
        """The remembered action for ``state`` (see :meth:`entry`), or None."""
        found = self.entry(state, proposed)
        return None if found is None else found.corrected_to

    def apply_record(self, record: Mapping[str, Any]) -> None:
        """Replay one history record: ``correction`` remembers, a failed ``outcome`` forgets.

        Raises NudgebotError on a malformed record of those types; other types are ignored.
        """
        kind = record.get("type")
        if kind == "correction":
            self._put(Correction.from_record(record))
        elif kind == "outcome" and record.get("outcome") == "failed":
            action = _action_from(record.get("action"), "action")
            if action is None:
                return
            self._drop(_situation_from(record.get("situation")), action)

    def __len__(self) -> int:
        return len(self._entries)

    def __iter__(self) -> Iterator[Correction]:
        """Corrections, oldest first."""
        with self._lock:
            return iter(list(self._entries.values()))

    def __repr__(self) -> str:
        return f"CorrectionMemory({len(self)} corrections)"
