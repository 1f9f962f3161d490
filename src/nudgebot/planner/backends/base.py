"""The one interface every planner backend implements.

A backend turns a chat (system prompt plus alternating user / assistant
messages, the last one the current user prompt) into one reply text. It is
told the valid replies (``choices``, in the paper's reply form
``# Place ; on the stove &``) so that it can constrain decoding where it
supports it; the planner still parses and validates whatever comes back.
Backends are chosen by name through :func:`nudgebot.planner.backends.create`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, NamedTuple


class PlannerRequest(NamedTuple):
    system: str                       # the system prompt
    messages: tuple[dict, ...]        # ({"role": "user"|"assistant", "content": str}, ...); last is "user"
    choices: tuple[str, ...]          # valid replies, e.g. ("# Place ; on the stove &", ...)
    hinted: bool = False              # the current user prompt states a remembered correction


class BackendReply(NamedTuple):
    text: str                         # the raw reply, reasoning included
    latency_s: float                  # wall time of the call
    meta: dict[str, Any]              # backend-specific facts (tokens, scores, model); never secrets


class Backend(ABC):
    """A planner backend. ``complete`` may raise NudgebotError (unreachable server, missing model)."""

    name: str = "backend"
    # answers at once from within the process (no model, no server): a session asks it inside the
    # control loop instead of in the planner's thread, so a run does not depend on thread timing
    immediate: bool = False

    @abstractmethod
    def complete(self, request: PlannerRequest) -> BackendReply:
        """Return one reply for the chat in ``request``."""

    @property
    def finished(self) -> str | None:
        """Why this backend will answer no more although nothing failed (a script whose replies are all
        used), as a sentence; None while it answers. The planner then holds without asking it."""
        return None

    def prefetch(self, request: PlannerRequest) -> None:
        """Optionally start, in the background, on a request expected next, so that ``complete`` of
        the same (or a similar) request returns sooner. Must not block; a request that ``complete``
        would refuse as malformed raises the same NudgebotError here, anything that goes wrong in the
        background is only noted. Default: nothing."""

    def close(self) -> None:
        """Release resources (a loaded model, an HTTP client). Idempotent."""
