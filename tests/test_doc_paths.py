"""Every path into the repository that the docs, docstrings and comments name exists."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PATH = re.compile(r"\b(?:tests|docs|tools|src)/[A-Za-z0-9_/.-]+\.(?:py|md|png|json|jsonl|toml)\b")


def test_named_paths_exist():
    sources = [ROOT / "README.md", *(ROOT / "docs").rglob("*.md")]
    for folder in ("src/nudgebot", "tests", "tools"):
        sources += (ROOT / folder).rglob("*.py")
    stale = sorted({f"{source.relative_to(ROOT)}: {path}" for source in sources
                    for path in PATH.findall(source.read_text(encoding="utf-8")) if not (ROOT / path).exists()})
    assert not stale, "\n".join(stale)
