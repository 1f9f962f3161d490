"""The text formats the local backend speaks: SmolLM2's ChatML, and a GBNF grammar of the choices."""

from __future__ import annotations

from typing import Sequence

from nudgebot.errors import NudgebotError
from nudgebot.planner.backends.base import PlannerRequest

REASONING_CHARS = 160  # bound of the grammar's free reasoning line
_ROLES = ("user", "assistant")


def render_chatml(system: str, messages: Sequence[dict]) -> str:
    """The chat as SmolLM2's template renders it, ending with the assistant header."""
    parts = [f"<|im_start|>system\n{system}<|im_end|>\n"]
    parts += [f"<|im_start|>{m['role']}\n{m['content']}<|im_end|>\n" for m in messages]
    return "".join(parts) + "<|im_start|>assistant\n"


def choices_grammar(choices: Sequence[str], reasoning_chars: int = REASONING_CHARS) -> str:
    """GBNF: a free reasoning line (no '#', bounded), a newline, one of ``choices``."""
    alternatives = " | ".join(_gbnf_literal(c) for c in dict.fromkeys(choices))
    return (f"root ::= reasoning \"\\n\" action\n"
            f"reasoning ::= [^\\n#]{{0,{reasoning_chars}}}\n"
            f"action ::= {alternatives}\n")


def _gbnf_literal(text: str) -> str:
    escaped = (text.replace("\\", "\\\\").replace('"', '\\"')
               .replace("\n", "\\n").replace("\r", "\\r").replace("\t", "\\t"))
    return f'"{escaped}"'


def check_request(request: PlannerRequest) -> None:
    """A request the local backend can render: choices, alternating roles, string contents, ending with the user."""
    if not request.choices:
        raise NudgebotError("the local backend needs at least one choice (valid reply) to pick from")
    if not request.messages or request.messages[-1].get("role") != "user":
        raise NudgebotError("the chat must end with a user message")
    for message in request.messages:
        if message.get("role") not in _ROLES or not isinstance(message.get("content"), str):
            raise NudgebotError("each message needs role 'user' or 'assistant' and string content; "
                                f"got {message!r}")
