"""nudgebot.files: every way a named file can be wrong is one line naming the file and what was expected."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from file_fuzz import check_loader
from nudgebot.errors import NudgebotError
from nudgebot.files import MAX_NESTING, MAX_TOML_BYTES, check_nesting, load_toml, load_toml_file, read_user_file, shown

EXPECTED = "a TOML test file"


def refused(path, match) -> str:
    with pytest.raises(NudgebotError, match=match) as info:
        load_toml(path, EXPECTED)
    message = str(info.value)
    assert "\n" not in message and message.startswith(shown(path)) and message.endswith(
        (f"expected {EXPECTED}", f"expected {EXPECTED} saved as UTF-8",
         f"expected {EXPECTED} with tables and arrays at most {MAX_NESTING} levels deep")), message
    return message


@pytest.mark.parametrize("data, match", [
    ("scène = 1\n".encode("latin-1"), r"not UTF-8 text \(byte 0xe8 on line 1\)"),
    ("a = 1\n".encode("utf-16"), "not UTF-8 text"),
    (b"\x89PNG\r\n\x1a\n\x00\x00", "not UTF-8 text"),
    (b"a = [\n", "invalid TOML"),
    (b"a = " + b"[" * 600 + b"]" * 600 + b"\n", "nested too deep"),
    (b"a = " + b"[" * (MAX_NESTING + 1) + b"]" * (MAX_NESTING + 1) + b"\n", "nested too deep"),
    (b"", "the file is empty"),
    (b" \n\t\n", "the file is empty"),
    (b"a = 1\n" + b"#" * MAX_TOML_BYTES, "larger than 1 MiB"),
])
def test_bad_contents_are_one_line(tmp_path, data, match):
    path = tmp_path / "f.toml"
    path.write_bytes(data)
    refused(path, match)


def test_nesting_at_the_limit_loads(tmp_path):
    path = tmp_path / "f.toml"
    depth = MAX_NESTING - 1  # the top-level table is one level
    path.write_text("a = " + "[" * depth + "]" * depth + "\n")
    assert load_toml(path, EXPECTED)["a"] is not None


def test_a_utf8_bom_is_accepted(tmp_path):
    path = tmp_path / "f.toml"
    path.write_bytes(b"\xef\xbb\xbfa = 1\n")
    assert load_toml(path, EXPECTED) == {"a": 1}


def test_missing_and_folder_are_one_line(tmp_path):
    refused(tmp_path / "nothing.toml", "file not found")
    refused(tmp_path, "is a folder")


def test_unreadable_is_one_line(tmp_path):
    plain = tmp_path / "plain.toml"
    plain.write_text("a = 1\n")
    refused(plain / "inside.toml", r"cannot read it \(Not a directory\)")


def test_unreadable_for_permissions_is_one_line(tmp_path):
    locked = tmp_path / "locked.toml"
    locked.write_text("a = 1\n")
    locked.chmod(0)
    try:
        if os.access(locked, os.R_OK):  # root reads anything
            pytest.skip("this user can read a file without read permission")
        refused(locked, r"cannot read it \(permission denied\)")
    finally:
        locked.chmod(0o600)


def test_a_path_that_cannot_be_printed_is_escaped(tmp_path):
    path = tmp_path / "bad\nname\x1b.toml"
    message = refused(path, "file not found")
    assert "\\n" in message and "\x1b" not in message


def test_check_nesting_walks_any_depth_without_recursion():
    value: list = []
    for _ in range(100_000):
        value = [value]
    with pytest.raises(NudgebotError, match="nested too deep"):
        check_nesting(value, "x", "y")
    check_nesting({"a": [[{"b": 1}]]}, "x", "y")


def test_parse_errors_are_prefixed_with_the_file(tmp_path):
    path = tmp_path / "f.toml"
    path.write_text("a = 1\n")

    def parse(table, name):
        assert name == "f"
        raise NudgebotError("a: expected 2")

    with pytest.raises(NudgebotError, match=f"^{path}: a: expected 2$"):
        load_toml_file(path, parse, EXPECTED)


def test_empty_allowed_when_asked(tmp_path):
    path = tmp_path / "h.jsonl"
    path.write_bytes(b"")
    assert read_user_file(path, "a history", allow_empty=True) == b""


_FOLDER = Path(tempfile.mkdtemp(prefix="nudgebot-files-fuzz-"))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(st.binary(max_size=400), st.text(max_size=200).map(str.encode)))
def test_fuzz_load_toml_takes_any_bytes(data):
    check_loader("load_toml", lambda p: load_toml(p, EXPECTED), _FOLDER / "any.toml", data)
