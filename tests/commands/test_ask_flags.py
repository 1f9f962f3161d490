"""The asking flags: off by default, checked values, one line and exit code 2 from the CLI."""

from __future__ import annotations

import argparse
import subprocess
import sys

import pytest

from nudgebot.commands.ask_flags import add_ask_flags, ask_config
from nudgebot.errors import NudgebotError
from nudgebot.planner.conformal import AskConfig


def parse(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    parser.add_argument("--backend", default="local")
    add_ask_flags(parser)
    return parser.parse_args(argv)


def test_off_by_default_and_the_defaults_with_ask():
    assert ask_config(parse()) is None
    assert ask_config(parse("--ask")) == AskConfig()
    assert ask_config(parse("--ask", "--ask-epsilon", "0.3", "--ask-wait", "2")) == AskConfig(0.3, 2.0)


@pytest.mark.parametrize("argv, message", [
    (("--ask", "--ask-epsilon", "0"), "--ask-epsilon: expected a miscoverage strictly between 0 and 1"),
    (("--ask", "--ask-epsilon", "1.2"), "--ask-epsilon: expected a miscoverage strictly between 0 and 1"),
    (("--ask", "--ask-wait", "-1"), "--ask-wait: expected seconds in"),
    (("--ask", "--ask-wait", "nan"), "--ask-wait: expected seconds in"),
    (("--ask-epsilon", "0.2"), "--ask-epsilon: only with --ask"),
    (("--ask", "--backend", "openai"), "--ask: needs the embedded model's scores"),
])
def test_bad_values_name_what_was_expected(argv, message):
    with pytest.raises(NudgebotError, match=message):
        ask_config(parse(*argv))


@pytest.mark.parametrize("command", [["demo"], ["tasks", "--generated", "1"], ["run", "push_to_stove", "--out", "x"],
                                     ["view"]])
def test_the_cli_prints_one_line_and_exits_2(command, tmp_path):
    done = subprocess.run([sys.executable, "-m", "nudgebot", *command, "--ask", "--ask-epsilon", "1"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "--ask-epsilon: expected a miscoverage strictly between 0 and 1" in lines[0]
