"""Planner backends by name: ``create("local" | "openai" | "scripted", **options)``.

- ``local``: an embedded llama.cpp model; no network, no key
  (:class:`nudgebot.planner.backends.local.LocalBackend`);
- ``openai``: any OpenAI-compatible chat server
  (:class:`nudgebot.planner.backends.openai_backend.OpenAIBackend`);
- ``scripted``: replies from a list, for tests and replays
  (:class:`nudgebot.planner.backends.scripted.ScriptedBackend`).

Backends are imported only when created, so using one never needs another's
dependencies (llama-cpp-python, openai).
"""

from __future__ import annotations

import inspect
from typing import Any

from nudgebot.errors import NudgebotError
from nudgebot.planner.backends.base import Backend

BACKEND_NAMES = ("local", "openai", "scripted")


def create(name: str, **options: Any) -> Backend:
    """Build the backend called ``name`` with its keyword ``options``."""
    if name == "scripted":
        from nudgebot.planner.backends.scripted import ScriptedBackend as cls
    elif name == "local":
        from nudgebot.planner.backends.local import LocalBackend as cls
    elif name == "openai":
        from nudgebot.planner.backends.openai_backend import OpenAIBackend as cls
    else:
        raise NudgebotError(f"unknown planner backend {name!r}; expected one of: {', '.join(BACKEND_NAMES)}")
    _check_options(name, cls, options)
    return cls(**options)


def _check_options(name: str, cls: type, options: dict[str, Any]) -> None:
    """A misspelt option is a NudgebotError naming the valid ones, not a TypeError."""
    signature = inspect.signature(cls)
    try:
        signature.bind(**options)
    except TypeError as error:
        valid = ", ".join(p for p in signature.parameters if p not in ("self", "args", "kwargs"))
        raise NudgebotError(f"{name} backend: {error}; its options are: {valid or 'none'}") from None
