"""The backend options a file or a caller may give, each checked before any backend is built.

A scenario's ``[planner]`` table sets them (``planner.timeout_s``, …) and :func:`create` passes
them to a constructor; both check them here, so a wrong type is a NudgebotError naming the
field, never a TypeError from inside a client.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any, Callable
from urllib.parse import urlsplit

from nudgebot.errors import NudgebotError

MAX_TIMEOUT_S = 3600.0
LOCAL_METHODS = ("score", "grammar")
_ENV_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def _text(value: Any, where: str, example: str) -> str:
    if not isinstance(value, str) or not value.strip() or not value.isprintable():
        raise NudgebotError(f"{where}: expected a non-empty line of text such as {example!r}, got {value!r}")
    return value


def check_model(value: Any, where: str) -> str:
    """A model name the server knows."""
    return _text(value, where, "gpt-4o")


def check_base_url(value: Any, where: str) -> str:
    """An ``http://`` or ``https://`` URL with a host."""
    _text(value, where, "http://127.0.0.1:8000/v1")
    shown = re.sub(r"//[^/]*@", "//", value)  # a password in the URL is not printed
    try:
        parts = urlsplit(value)
        parts.port  # a port that is not a number raises here
    except ValueError as error:
        raise NudgebotError(f"{where}: not a URL ({error}); expected one such as "
                            f"'http://127.0.0.1:8000/v1', got {shown!r}") from None
    if parts.scheme not in ("http", "https") or not parts.hostname:
        raise NudgebotError(f"{where}: expected an http:// or https:// URL with a host, such as "
                            f"'http://127.0.0.1:8000/v1', got {shown!r}")
    return value


def check_count(value: Any, where: str, least: int) -> int:
    """An integer >= ``least``."""
    if isinstance(value, bool) or not isinstance(value, int) or value < least:
        raise NudgebotError(f"{where}: expected an integer >= {least}, got {value!r}")
    return value


def check_number(value: Any, where: str, low: float, high: float) -> float:
    """A finite number in [low, high]."""
    if (isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value)
            or not low <= value <= high):
        raise NudgebotError(f"{where}: expected a number in [{low:g}, {high:g}], got {value!r}")
    return float(value)


def check_api_key_env(value: Any, where: str) -> str:
    """The name of an environment variable (the key itself is never in a file)."""
    if not isinstance(value, str) or not _ENV_NAME.fullmatch(value):
        raise NudgebotError(f"{where}: expected the name of an environment variable such as 'OPENAI_API_KEY', "
                            f"got {value!r}")
    return value


def check_timeout_s(value: Any, where: str) -> float:
    """Seconds a decision may take, in (0, MAX_TIMEOUT_S]."""
    if (isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value)
            or not 0 < value <= MAX_TIMEOUT_S):
        raise NudgebotError(f"{where}: expected a number of seconds > 0 and at most {MAX_TIMEOUT_S:g}, "
                            f"got {value!r}")
    return float(value)


def check_model_path(value: Any, where: str) -> str:
    """A GGUF file that exists (relative paths from the working folder)."""
    _text(value, where, "models/smollm2.gguf")
    try:
        exists = Path(value).is_file()
    except (OSError, ValueError):
        exists = False
    if not exists:
        raise NudgebotError(f"{where}: file not found: {value!r}; expected a GGUF model file")
    return value


def check_method(value: Any, where: str) -> str:
    """How the local backend picks among the valid replies."""
    if not isinstance(value, str) or value not in LOCAL_METHODS:
        raise NudgebotError(f"{where}: expected one of {', '.join(LOCAL_METHODS)}, got {value!r}")
    return value


# The options a scenario file may set, by backend, with their checks.
FILE_OPTIONS: dict[str, dict[str, Callable[[Any, str], Any]]] = {
    "openai": {"model": check_model, "base_url": check_base_url, "api_key_env": check_api_key_env,
               "timeout_s": check_timeout_s},
    "local": {"model_path": check_model_path, "method": check_method},
    "scripted": {},
}


def check_file_options(backend: str, options: dict[str, Any], where: str) -> dict[str, Any]:
    """``options`` of a file's ``[planner]`` for ``backend``, each checked; a NudgebotError names
    ``where.key`` (an unknown key, one of another backend, or a wrong value)."""
    mine = FILE_OPTIONS[backend]
    every = {key: name for name, checks in FILE_OPTIONS.items() for key in checks}
    checked = {}
    for key, value in options.items():
        if key not in every:
            raise NudgebotError(f"{where}: unknown field {key!r}; expected some of "
                                f"{sorted(every) + ['backend', 'memory', 'replies']}")
        if key not in mine:
            raise NudgebotError(f"{where}.{key}: an option of the {every[key]} backend, but {where}.backend "
                                f"is {backend!r}")
        checked[key] = mine[key](value, f"{where}.{key}")
    return checked
