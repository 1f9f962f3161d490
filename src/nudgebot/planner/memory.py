"""Correction memory: what the person pushed the robot to, in which situation.

The paper keeps corrections only as interaction history and names retrieval as
future work (§V). This memory is that retrieval: a correction is stored under
the situation the planner saw when it proposed the corrected action — what the
robot holds, what the human holds, what the human approaches, and what just
happened (the last action and its outcome) — and the planner action that was
corrected, and maps to the action the person pushed the robot to. A task that
comes back to the same holdings at two steps (holding the gallon to pour, then to
put it back) has two situations, told apart by the action just done: a
correction at one step is never hinted at the other. The newest correction of a
situation wins, and an action the person corrected away in a situation is never
returned for it. A remembered action that then fails in its situation is
forgotten, so a planner that follows memory cannot loop on it.

A state that reports a correction still under way (a correction and no outcome:
the paper's Interaction 4, pushed over the new place with the item still in hand)
is the corrected step asked again: its entry is the remembered correction of its
holdings to the place it reports.

The memory persists as records in the session history (``"correction"`` and
``"outcome"`` lines) and is rebuilt from them with :meth:`CorrectionMemory.apply_record`.
Records written before the situation held the last action and outcome, or where the
containers stand, are read too (docs/history.md).

Every step is remembered, not only the corrected ones: an action the person let run to completion
is remembered as *accepted* in the situation it was chosen in ("here the robot did X and the person
let it run"), so a step the planner once got right by itself is hinted as well. The situation also
holds where every container stands (which place it is at), so two steps with the same holdings and
the same last action — the gallon picked once to go to the sink, once to pour — are told apart.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Any, Iterator, Mapping, NamedTuple

from nudgebot.errors import NudgebotError
from nudgebot.planner.prompts import OUTCOMES, PlannerState, situation_text
from nudgebot.task.actions import SemanticAction

_HOLDINGS = ("robot_holding", "human_holding", "human_approaching")


Placements = tuple[tuple[str, str | None], ...]


class Situation(NamedTuple):
    """The part of a state a correction is remembered under: holdings and approach (names or None),
    the last action (None at a task's start), its outcome ("succeeded", "failed" or None), and where
    each container nobody holds stands ((name, place or None) sorted by name; None: not recorded, a
    record of the older form, which then matches wherever things stand)."""

    robot_holding: str | None
    human_holding: str | None
    human_approaching: str | None
    last_action: SemanticAction | None = None
    last_outcome: str | None = None
    placements: Placements | None = ()

    @classmethod
    def of(cls, state: PlannerState) -> "Situation":
        if not isinstance(state, PlannerState):
            raise NudgebotError(f"correction memory: expected a PlannerState, got {type(state).__name__}")
        return cls(state.robot_holding, state.human_holding, state.human_approaching, state.last_action,
                   state.last_outcome, state.placements)

    def fits(self, other: "Situation") -> bool:
        """The same situation; a side whose placements were not recorded (None) fits any placements."""
        if self[:5] != other[:5]:
            return False
        return self.placements is None or other.placements is None or self.placements == other.placements

    @property
    def text(self) -> str:
        return situation_text(self.robot_holding, self.human_holding, self.human_approaching)

    @property
    def holdings(self) -> tuple[str | None, str | None, str | None]:
        return self.robot_holding, self.human_holding, self.human_approaching

    def to_record(self) -> dict[str, Any]:
        return {"robot_holding": self.robot_holding, "human_holding": self.human_holding,
                "human_approaching": self.human_approaching,
                "last_action": None if self.last_action is None else self.last_action.text,
                "last_outcome": self.last_outcome,
                "placements": None if self.placements is None else dict(self.placements)}


@dataclass(frozen=True)
class Correction:
    """One remembered step: in ``situation``, ``corrected_from`` (None = unknown) became ``corrected_to``;
    or, ``accepted``, the robot did ``corrected_to`` and the person let it run (``corrected_from`` None)."""

    situation: Situation
    corrected_from: SemanticAction | None
    corrected_to: SemanticAction
    accepted: bool = False

    def __post_init__(self) -> None:
        if self.accepted and self.corrected_from is not None:
            raise NudgebotError("correction memory: an accepted action has no corrected_from")

    def to_record(self) -> dict[str, Any]:
        return {"situation": self.situation.to_record(),
                "corrected_from": None if self.corrected_from is None else self.corrected_from.text,
                "corrected_to": self.corrected_to.text}

    @classmethod
    def from_record(cls, record: Mapping[str, Any]) -> "Correction":
        situation = _situation_from(record.get("situation"), record)
        to = _action_from(record.get("corrected_to"), "corrected_to")
        if to is None:
            raise NudgebotError("correction record: corrected_to expected an action, got null")
        return cls(situation, _action_from(record.get("corrected_from"), "corrected_from"), to)


def _situation_from(raw: Any, record: Mapping[str, Any]) -> Situation:
    """A record's situation. One written before it held the last action and outcome has them from the
    record's ``after`` (the last action) and ``state`` (its outcome; "succeeded" if the state is absent),
    or, an outcome record, none (its :func:`_partial` matches any last action)."""
    if not isinstance(raw, Mapping):
        raise NudgebotError("record: situation expected an object with robot_holding, human_holding, "
                            "human_approaching, last_action, last_outcome")
    values: list[Any] = []
    for name in _HOLDINGS:
        value = raw.get(name)
        if value is not None and not isinstance(value, str):
            raise NudgebotError(f"record: situation.{name} expected a name or null, got {value!r}")
        values.append(value)
    if "last_action" in raw:
        last, outcome = _action_from(raw.get("last_action"), "situation.last_action"), raw.get("last_outcome")
    else:  # the older form
        last = _action_from(record.get("after"), "after")
        state = record.get("state")
        outcome = state.get("last_outcome") if isinstance(state, Mapping) else ("succeeded" if last else None)
    if outcome not in (None, *OUTCOMES) or (outcome is not None and last is None):
        raise NudgebotError(f"record: situation.last_outcome expected succeeded, failed or null (null without "
                            f"a last action), got {outcome!r}")
    return Situation(*values, last, outcome, _placements_from(raw.get("placements")))


def _placements_from(raw: Any) -> Placements | None:
    """A record's placements ({container: place or null}); None when absent (the older form)."""
    if raw is None:
        return None
    if not isinstance(raw, Mapping) or not all(
            isinstance(k, str) and k and (v is None or (isinstance(v, str) and v)) for k, v in raw.items()):
        raise NudgebotError(f"record: situation.placements expected an object of container: place or null, "
                            f"got {raw!r}")
    return tuple(sorted(raw.items()))


def _partial(record: Mapping[str, Any]) -> bool:
    """Whether an outcome record is of the older form, whose situation has no last action."""
    raw = record.get("situation")
    return isinstance(raw, Mapping) and "last_action" not in raw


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
        self._entries: dict[tuple[Situation, SemanticAction | None, bool], Correction] = {}
        for correction in corrections:
            self._put(correction)

    def _put(self, correction: Correction) -> None:
        if not isinstance(correction, Correction):
            raise NudgebotError(f"correction memory: expected a Correction, got {type(correction).__name__}")
        key = (correction.situation, correction.corrected_from, correction.accepted)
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
        correction = Correction(Situation.of(state), corrected_from, corrected_to)
        self._put(correction)
        return correction

    def accept(self, state: PlannerState, action: SemanticAction) -> Correction:
        """Store that in ``state``'s situation the robot did ``action`` and the person let it run."""
        if not isinstance(action, SemanticAction):
            raise NudgebotError(f"correction memory: action expected a SemanticAction, got {type(action).__name__}")
        accepted = Correction(Situation.of(state), None, action, accepted=True)
        self._put(accepted)
        return accepted

    def forget(self, state: PlannerState, action: SemanticAction) -> int:
        """Drop what is remembered to do in ``state``'s situation if it is ``action``; returns how many."""
        situation = Situation.of(state)
        return self._drop(lambda c: c.situation.fits(situation), action)

    def _drop(self, in_situation, action: SemanticAction) -> int:
        with self._lock:
            keys = [k for k, c in self._entries.items() if in_situation(c) and c.corrected_to == action]
            for key in keys:
                del self._entries[key]
        return len(keys)

    def entry(self, state: PlannerState, proposed: SemanticAction | None = None) -> Correction | None:
        """The newest correction or accepted action in ``state``'s situation whose action is valid in
        ``state`` and was not corrected away in that situation since (a later correction from it), or None.

        With ``proposed``, only a correction of exactly that planner action counts. A state reporting a
        correction under way (see the module docstring) is the corrected step's situation, whatever its
        last action: the newest correction of its holdings to the reported place.
        """
        situation = Situation.of(state)
        if state.correction is not None and state.last_outcome is None:
            item = state.correction.item

            def matches(c: Correction) -> bool:
                return not c.accepted and c.situation.holdings == situation.holdings and c.corrected_to.item == item
        else:
            def matches(c: Correction) -> bool:
                return c.situation.fits(situation)
        valid = set(state.valid_actions)
        corrected_away: set[SemanticAction] = set()
        with self._lock:
            newest_first = [c for c in reversed(self._entries.values()) if matches(c)]
        for correction in newest_first:
            if (correction.corrected_to in valid and correction.corrected_to not in corrected_away
                    and (proposed is None or correction.corrected_from == proposed)):
                return correction
            if correction.corrected_from is not None:
                corrected_away.add(correction.corrected_from)
        return None

    def lookup(self, state: PlannerState, proposed: SemanticAction | None = None) -> SemanticAction | None:
        """The remembered action for ``state`` (see :meth:`entry`), or None."""
        found = self.entry(state, proposed)
        return None if found is None else found.corrected_to

    def apply_record(self, record: Mapping[str, Any]) -> None:
        """Replay one history record: ``correction`` remembers, an accepted ``outcome`` (``"accepted":
        true``, succeeded) remembers the action as accepted, a failed ``outcome`` forgets.

        Raises NudgebotError on a malformed record of those types; other types are ignored.
        """
        kind = record.get("type")
        if kind == "correction":
            self._put(Correction.from_record(record))
        elif kind == "outcome" and record.get("accepted", False) is not False:
            action = _action_from(record.get("action"), "action")
            if record.get("accepted") is not True or record.get("outcome") != "succeeded" or action is None:
                raise NudgebotError("outcome record: accepted expected true with a succeeded action, or false")
            self._put(Correction(_situation_from(record.get("situation"), record), None, action, accepted=True))
        elif kind == "outcome" and record.get("outcome") == "failed":
            action = _action_from(record.get("action"), "action")
            if action is None:
                return
            situation = _situation_from(record.get("situation"), record)
            if _partial(record):  # the older form: any last action
                self._drop(lambda c: c.situation.holdings == situation.holdings, action)
            else:
                self._drop(lambda c: c.situation.fits(situation), action)

    def __len__(self) -> int:
        return len(self._entries)

    def __iter__(self) -> Iterator[Correction]:
        """Corrections, oldest first."""
        with self._lock:
            return iter(list(self._entries.values()))

    def __repr__(self) -> str:
        return f"CorrectionMemory({len(self)} corrections)"
