"""The README's layout section names every package and module there is, and nothing that is not."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "nudgebot"
# Described as a whole in the layout ("sweep/ (randomized pushes and bumps on Ray)", "backends/ (…)",
# "commands/ one module per `nudgebot` command").
DESCRIBED_AS_A_WHOLE = {"sweep", "backends", "commands"}


def layout_block() -> str:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## Layout", 1)[1].split("\n## ", 1)[0]
    return section.split("```", 2)[1]


def modules() -> list[Path]:
    return [p for p in PACKAGE.rglob("*.py") if p.name not in ("__init__.py", "__main__.py")
            and not DESCRIBED_AS_A_WHOLE & set(p.relative_to(PACKAGE).parts[:-1])]


def test_every_module_and_package_is_named():
    block = layout_block()
    named = set(re.findall(r"[A-Za-z_0-9]+\.py", block))
    missing = sorted(str(p.relative_to(PACKAGE)) for p in modules() if p.name not in named)
    assert not missing, f"README layout does not name: {missing}"
    packages = {p.name for p in PACKAGE.rglob("*") if p.is_dir() and (p / "__init__.py").exists()}
    assert not sorted(n for n in packages if f"{n}/" not in block), "README layout misses a package"


def test_every_module_named_exists():
    names = {p.name for p in PACKAGE.rglob("*.py")} | {p.name for p in (ROOT / "tests").rglob("*.py")}
    stale = sorted(n for n in set(re.findall(r"[A-Za-z_0-9]+\.py", layout_block())) if n not in names)
    assert not stale, f"README layout names files that do not exist: {stale}"
