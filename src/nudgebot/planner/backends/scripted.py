"""A deterministic backend that answers from a list of replies.

A real backend, not a test double: it runs planner logic end to end without a
model (tests, demos, replaying a recorded session's replies, the recall
experiment's filler interactions). Every request it receives is kept in
``requests`` so a caller can inspect exactly what the planner sent.
"""

from __future__ import annotations

import time
from typing import Mapping, Sequence

from nudgebot.errors import NudgebotError
from nudgebot.planner.backends.base import Backend, BackendReply, PlannerRequest


class ScriptedBackend(Backend):
    """Return ``replies`` in order, one per ``complete`` call.

    Args:
        replies: the reply texts, used in order.
        repeat_last: when the list is used up, keep returning the last reply instead of raising.
        scores: optional, one ranking per reply (valid reply -> score, higher is better), reported as the
            reply's ``meta["scores"]`` as the embedded model reports its own (a recorded run's, a test's).

    When no reply is left (and not ``repeat_last``) the script has finished: :attr:`finished` says so,
    and ``complete`` raises NudgebotError.
    """

    name = "scripted"
    immediate = True  # the session asks it in the loop: a scripted run is the same every time

    def __init__(self, replies: Sequence[str], repeat_last: bool = False,
                 scores: Sequence[Mapping[str, float]] | None = None) -> None:
        if isinstance(replies, (str, bytes)) or not hasattr(replies, "__iter__"):
            raise NudgebotError(f"scripted backend: replies expected a list of strings, got {type(replies).__name__}")
        replies = list(replies)
        for i, reply in enumerate(replies):
            if not isinstance(reply, str):
                raise NudgebotError(f"scripted backend: replies[{i}] expected a string, got {type(reply).__name__}")
        if not isinstance(repeat_last, bool):
            raise NudgebotError(f"scripted backend: repeat_last expected true or false, got {repeat_last!r}")
        if repeat_last and not replies:
            raise NudgebotError("scripted backend: repeat_last needs at least one reply to repeat")
        if scores is not None:
            scores = list(scores)
            if len(scores) != len(replies) or not all(
                    isinstance(s, Mapping) and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                   for v in s.values()) for s in scores):
                raise NudgebotError("scripted backend: scores expected one mapping of reply -> number per reply")
        self.scores = None if scores is None else tuple({str(k): float(v) for k, v in s.items()} for s in scores)
        self.replies: tuple[str, ...] = tuple(replies)
        self.repeat_last = repeat_last
        self.requests: list[PlannerRequest] = []
        self._next = 0

    @property
    def remaining(self) -> int:
        """Replies not yet used (ignores ``repeat_last``)."""
        return len(self.replies) - self._next

    @property
    def finished(self) -> str | None:
        """The sentence "the script finished: …" once every reply is used (never with ``repeat_last``),
        else None."""
        n = len(self.replies)
        if self.repeat_last or self._next < n:
            return None
        used = "it is empty" if n == 0 else "its one reply used" if n == 1 else f"all {n} replies used"
        return f"the script finished: {used}, no replies left"

    def complete(self, request: PlannerRequest) -> BackendReply:
        start = time.perf_counter()
        self.requests.append(request)
        if self._next < len(self.replies):
            index = self._next
            self._next += 1
        elif self.repeat_last:
            index = len(self.replies) - 1
        else:
            raise NudgebotError(f"scripted backend: {self.finished}; give more replies or repeat_last=True")
        meta = {"index": index} if self.scores is None else {"index": index, "scores": dict(self.scores[index])}
        return BackendReply(self.replies[index], time.perf_counter() - start, meta)

    def __repr__(self) -> str:
        return f"ScriptedBackend({len(self.replies)} replies, next={self._next}, repeat_last={self.repeat_last})"
