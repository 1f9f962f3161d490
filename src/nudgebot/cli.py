"""`nudgebot …`: the command line.

Each command lives in its own module exposing ``register(subparsers)``, which
adds its parser and sets ``func(args) -> int``. Any :class:`NudgebotError`
becomes one line on stderr and exit code 2; Ctrl-C exits with 130; a run or demo that did nothing
(the planner never gave a usable action, no episode completed) exits with 3
(:mod:`nudgebot.commands.exit_codes`).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from nudgebot import __version__
from nudgebot.commands.exit_codes import BAD_INPUT, INTERRUPTED
from nudgebot.errors import NudgebotError

# Modules whose ``register`` adds a command; imported lazily so `nudgebot --help` stays fast.
COMMAND_MODULES = (
    "nudgebot.commands.demo",
    "nudgebot.commands.run",
    "nudgebot.commands.view",
    "nudgebot.commands.recall",
    "nudgebot.commands.bench",
    "nudgebot.commands.serve_model",
    "nudgebot.commands.sweep",
    "nudgebot.commands.calibrate",
    "nudgebot.commands.tasks",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="nudgebot",
        description="LLM-planned robot actions that people correct by pushing the robot.")
    parser.add_argument("--version", action="version", version=f"nudgebot {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module_name in COMMAND_MODULES:
        importlib.import_module(module_name).register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except NudgebotError as error:
        print(f"nudgebot: error: {one_line(str(error))}", file=sys.stderr)
        return BAD_INPUT
    except KeyboardInterrupt:
        print("nudgebot: interrupted", file=sys.stderr)
        return INTERRUPTED


def one_line(text: str) -> str:
    """``text`` on one line, whatever it quotes: line breaks become spaces, other control characters
    their escapes."""
    return "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in " ".join(text.split()))


if __name__ == "__main__":
    raise SystemExit(main())
