"""Generated files for the loaders' fuzz tests: random bytes, and valid files mutated (types, values,
nesting, names, encodings), written as TOML or JSON lines.

``check_loader`` runs a loader on one generated file and fails on anything but success or a one-line
NudgebotError naming the file; it tags each outcome as a hypothesis event, so
``pytest --hypothesis-show-statistics`` shows how many files each loader loaded and refused.
"""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path
from typing import Any, Callable

from hypothesis import event
from hypothesis import strategies as st

from nudgebot.errors import NudgebotError
from nudgebot.files import shown


class Deep:
    """An array nested ``depth`` deep, written as brackets (no recursion in the writer)."""

    def __init__(self, depth: int) -> None:
        self.depth = depth


def toml_value(value: Any) -> str:
    """``value`` as a TOML inline value (strings as basic strings, tables inline)."""
    if isinstance(value, Deep):
        return "[" * value.depth + "]" * value.depth
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))} = {toml_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(type(value).__name__)


def json_value(value: Any) -> str:
    """``value`` as JSON (NaN and infinities as Python's json writes them, a Deep as brackets)."""
    if isinstance(value, Deep):
        return "[" * value.depth + "]" * value.depth
    if isinstance(value, list):
        return "[" + ", ".join(json_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))}: {json_value(v)}" for k, v in value.items()) + "}"
    return json.dumps(value)


def toml_text(table: dict) -> str:
    """A TOML document whose top-level keys are ``table``'s."""
    return "".join(f"{json.dumps(str(k))} = {toml_value(v)}\n" for k, v in table.items())


NAMES = st.one_of(
    st.text(max_size=12),
    st.text(alphabet=st.characters(codec="utf-8"), max_size=6).map(lambda s: s + "\x00"),
    st.sampled_from(["", " pot", "pot ", "a\nb", "\x1b[31mred", "x" * 200, "on the stove", "cooking pot",
                     "beans", "#;&", "\u202e", "\ufeff", "\u2028"]),
)
SCALARS = st.one_of(
    st.integers(min_value=-(2 ** 63), max_value=2 ** 63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, -1, 1e308, -1e308, 5e-324, 0.0, -0.0, 36_001, 100_001]),
    st.booleans(),
    NAMES,
)
JUNK = st.recursive(SCALARS, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                     st.dictionaries(NAMES, inner, max_size=3)), max_leaves=8)


def _paths(document: Any) -> list[tuple]:
    """Every key / index path into ``document`` (walked without recursion)."""
    paths, stack = [], [((), document)]
    while stack:
        path, item = stack.pop()
        children = item.items() if isinstance(item, dict) else enumerate(item) if isinstance(item, list) else ()
        for key, child in children:
            paths.append(path + (key,))
            stack.append((path + (key,), child))
    return paths


def _copy(document: Any) -> Any:
    return copy.deepcopy(document)


def _parent(document: Any, path: tuple) -> Any:
    for key in path[:-1]:
        document = document[key]
    return document


@st.composite
def mutated(draw, documents: list[dict]) -> dict:
    """One of ``documents`` with one to three mutations: a value replaced (junk, a name, nesting up to
    20,000 deep), a key deleted or added, an array entry duplicated."""
    document = _copy(draw(st.sampled_from(documents)))
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(document)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = _parent(document, path)
        key = path[-1]
        how = draw(st.sampled_from(["junk", "name", "deep", "delete", "add", "duplicate", "number"]))
        if how == "junk":
            parent[key] = draw(JUNK)
        elif how == "name":
            parent[key] = draw(NAMES)
        elif how == "number":
            parent[key] = draw(SCALARS)
        elif how == "deep":
            parent[key] = Deep(draw(st.sampled_from([2, 5, 33, 40, 600, 3000, 20_000])))
        elif how == "delete":
            del parent[key]
        elif how == "add" and isinstance(parent, dict):
            parent[draw(NAMES)] = draw(JUNK)
        elif how == "duplicate" and isinstance(parent, list):
            parent.insert(key, _copy(parent[key]))
    return document


def raw_variants(texts: list[str]) -> st.SearchStrategy[bytes]:
    """Bytes near valid files: other encodings, truncated, a byte changed, random bytes, empty."""
    text = st.sampled_from(texts)
    return st.one_of(
        st.binary(max_size=600),
        text.map(lambda t: t.encode("utf-16")),
        text.map(lambda t: (t + "# café ü\n").encode("latin-1", errors="replace")),
        st.tuples(text, st.floats(0, 1)).map(lambda p: p[0].encode()[:int(len(p[0].encode()) * p[1])]),
        st.tuples(text, st.integers(0, 10_000), st.integers(0, 255)).map(
            lambda p: _flip(p[0].encode(), p[1], p[2])),
        st.sampled_from([b"", b"   \n\t", b"\xef\xbb\xbf", b"\x00" * 64, b"[[[[" * 300, b"a = " + b"[" * 20_000]),
    )


def _flip(data: bytes, at: int, byte: int) -> bytes:
    at %= max(len(data), 1)
    return data[:at] + bytes([byte]) + data[at + 1:]


def check_loader(name: str, load: Callable[[Path], Any], path: Path, data: bytes,
                 prefix: str | None = None) -> None:
    """Write ``data`` to ``path`` and load it: success, or a NudgebotError on one line that starts with
    ``prefix`` (default: the file); any other exception fails the test."""
    path.write_bytes(data)
    try:
        load(path)
    except NudgebotError as error:
        message = str(error)
        assert "\n" not in message and "\r" not in message, message
        assert message.startswith(prefix if prefix is not None else shown(path)), message
        event(f"{name}: refused")
        return
    event(f"{name}: loaded")
