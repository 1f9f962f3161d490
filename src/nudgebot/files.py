"""Reading the files a user names: scenario, task, history and calibration files.

Every way a named file can be wrong — missing, a directory, unreadable, empty, too large, not
UTF-8, not TOML, nested too deep — is one :class:`NudgebotError` whose one-line message starts
with the file and says what was expected. Nothing here knows what the file means: the caller
parses the table (:func:`load_toml_file`) or the lines (:func:`read_user_file`).
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any, Callable, TypeVar

from nudgebot.errors import NudgebotError

T = TypeVar("T")

MAX_TOML_BYTES = 1 << 20         # 1 MiB: a configuration file, never data
MAX_JSON_LINES_BYTES = 256 << 20  # 256 MiB: a long history
MAX_NESTING = 32                 # tables and arrays inside one another; the formats need 3


def shown(text: object) -> str:
    """``text`` as it may be printed on one line: as is when printable, else its repr (control
    characters, NUL, line breaks escaped)."""
    text = str(text)
    return text if text.isprintable() else repr(text)


def read_user_file(path: str | Path, expected: str, *, max_bytes: int = MAX_TOML_BYTES,
                   allow_empty: bool = False) -> bytes:
    """The bytes of the file at ``path``; a NudgebotError ``"<path>: <problem>; expected <expected>"``
    if it is missing, a directory, unreadable, larger than ``max_bytes`` or (unless ``allow_empty``)
    empty or only whitespace."""
    path = Path(path)
    where = shown(path)
    try:
        if path.is_dir():
            raise NudgebotError(f"{where}: is a folder; expected {expected}")
        with path.open("rb") as handle:
            data = handle.read(max_bytes + 1)
    except FileNotFoundError:
        raise NudgebotError(f"{where}: file not found; expected {expected}") from None
    except PermissionError:
        raise NudgebotError(f"{where}: cannot read it (permission denied); expected {expected}") from None
    except OSError as error:
        raise NudgebotError(f"{where}: cannot read it ({error.strerror or type(error).__name__}); "
                            f"expected {expected}") from None
    except ValueError as error:  # a NUL in the path
        raise NudgebotError(f"{where}: not a usable path ({error}); expected {expected}") from None
    if len(data) > max_bytes:
        raise NudgebotError(f"{where}: larger than {_size(max_bytes)}; expected {expected}")
    if not allow_empty and not data.strip():
        raise NudgebotError(f"{where}: the file is empty; expected {expected}")
    return data


def decode_utf8(data: bytes, where: str, expected: str) -> str:
    """``data`` as text; a NudgebotError naming the first byte that is not UTF-8."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        line = data[:error.start].count(b"\n") + 1
        raise NudgebotError(f"{where}: not UTF-8 text (byte 0x{data[error.start]:02x} on line {line}); "
                            f"expected {expected} saved as UTF-8") from None


def load_toml(path: str | Path, expected: str) -> dict[str, Any]:
    """The table of the TOML file at ``path``; every failure (see :func:`read_user_file`, plus not
    UTF-8, invalid TOML, nested deeper than ``MAX_NESTING``) a one-line NudgebotError naming the file."""
    where = shown(Path(path))
    text = decode_utf8(read_user_file(path, expected), where, expected).removeprefix("\ufeff")  # an editor's BOM
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise NudgebotError(f"{where}: invalid TOML: {shown(error)}; expected {expected}") from None
    except RecursionError:
        raise NudgebotError(f"{where}: nested too deep; expected {expected} with tables and arrays "
                            f"at most {MAX_NESTING} levels deep") from None
    check_nesting(data, where, expected)
    return data


def check_nesting(value: Any, where: str, expected: str, limit: int = MAX_NESTING) -> None:
    """A NudgebotError naming ``where`` if lists and dicts in ``value`` nest deeper than ``limit``
    (walked without recursion, so any depth is safe)."""
    stack = [(value, 1)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, dict):
            children = item.values()
        elif isinstance(item, list):
            children = item
        else:
            continue
        if depth > limit:
            raise NudgebotError(f"{where}: nested too deep; expected {expected} with tables and arrays "
                                f"at most {limit} levels deep")
        stack.extend((child, depth + 1) for child in children)


def load_toml_file(path: str | Path, parse: Callable[..., T], expected: str) -> T:
    """``parse(table, name=file stem)`` of the TOML file at ``path`` (:func:`load_toml`); a NudgebotError
    of ``parse`` comes back prefixed with the file, so every message names it."""
    path = Path(path)
    data = load_toml(path, expected)
    try:
        return parse(data, name=shown(path.stem))
    except NudgebotError as error:
        raise NudgebotError(f"{shown(path)}: {error}") from None


def _size(n: int) -> str:
    return f"{n >> 20} MiB" if n >= 1 << 20 else f"{n} bytes"
