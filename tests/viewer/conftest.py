"""Fixtures: the viewer served in-process on a free port, with a scripted carry-the-pot scenario."""

from __future__ import annotations

from pathlib import Path
from typing import Iterator

import pytest

from nudgebot.scenario import resolve_scenario
from nudgebot.viewer.runner import SimRunner
from nudgebot.viewer.server import ViewerServer

# The robot carries the pot toward the counter; no scripted push: the test's mouse is the person.
CARRY_POT = """\
scene = "kitchen"

[robot]
holding = "cooking pot"

[planner]
backend = "scripted"
replies = ["# Place ; on the counter &"]

[run]
seed = 0
particles = 500
"""


@pytest.fixture
def carry_pot_file(tmp_path: Path) -> Path:
    path = tmp_path / "carry_pot.toml"
    path.write_text(CARRY_POT, encoding="utf-8")
    return path


@pytest.fixture
def carry_pot(carry_pot_file: Path):
    return resolve_scenario(str(carry_pot_file))


@pytest.fixture
def idle_viewer(carry_pot) -> Iterator[tuple[SimRunner, ViewerServer]]:
    """Served, but the sim not started yet: a test can load the page first, then ``runner.start()``."""
    runner = SimRunner(carry_pot)
    server = ViewerServer(runner, port=0)
    server.start()
    try:
        yield runner, server
    finally:
        server.close()
        runner.stop()


@pytest.fixture
def viewer(idle_viewer) -> tuple[SimRunner, ViewerServer]:
    runner, server = idle_viewer
    runner.start()
    return runner, server
