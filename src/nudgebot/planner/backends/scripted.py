"""A deterministic backend that answers from a list of replies.

A real backend, not a test double: it runs planner logic end to end without a
model (tests, demos, replaying a recorded session's replies, the recall
experiment's filler interactions). Every request it receives is kept in
``requests`` so a caller can inspect exactly what the planner sent.
"""

from __future__ import annotations

import time
from typing import Sequence

from nudgebot.errors import NudgebotError
from nudgebot.planner.backends.base import Backend, BackendReply, PlannerRequest


class ScriptedBackend(Backend):
    """Return ``replies`` in order, one per ``complete`` call.

    Args:
        replies: the reply texts, used in order.
        repeat_last: when the list is used up, keep returning the last reply instead of raising.

    When no reply is left (and not ``repeat_last``) the script has finished: :attr:`finished` says so,
    and ``complete`` raises NudgebotError.
    """

    name = "scripted"
    immediate = True  # the session asks it in the loop: a scripted run is the same every time

    def __init__(self, replies: Sequence[str], repeat_last: bool = False) -> None:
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
        return BackendReply(self.replies[index], time.perf_counter() - start, {"index": index})

    def __repr__(self) -> str:
        return f"ScriptedBackend({len(self.replies)} replies, next={self._next}, repeat_last={self.repeat_last})"
