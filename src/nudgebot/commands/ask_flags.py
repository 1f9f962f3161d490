"""The asking flags (``--ask``, ``--ask-epsilon``, ``--ask-wait``), shared by the commands that run a planner."""

from __future__ import annotations

import argparse
from dataclasses import replace

from nudgebot.errors import NudgebotError


def add_ask_flags(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--ask", action="store_true",
                        help="when the embedded model is unsure (a conformal prediction set of more than one "
                             "action), hold compliant and let the person's nudge choose (docs/asking.md)")
    parser.add_argument("--ask-epsilon", type=float, default=None, metavar="ε",
                        help="with --ask: how often the set may miss the wanted action, in (0, 1) "
                             "(default: the one chosen on the development set, docs/asking.md)")
    parser.add_argument("--ask-wait", type=float, default=None, metavar="S",
                        help="with --ask: seconds to wait for a nudge before taking the top option (default 4)")


def ask_config(args: argparse.Namespace):
    """The flags as an :class:`~nudgebot.planner.conformal.AskConfig`, None without ``--ask``;
    NudgebotError for a bad value or an option without ``--ask``."""
    if not args.ask:
        for flag, value in (("--ask-epsilon", args.ask_epsilon), ("--ask-wait", args.ask_wait)):
            if value is not None:
                raise NudgebotError(f"{flag}: only with --ask")
        return None
    if getattr(args, "backend", None) == "openai":
        raise NudgebotError("--ask: needs the embedded model's scores (--backend local), not --backend openai")
    from nudgebot.planner.conformal import AskConfig  # on use: numpy stays out of `nudgebot --help`

    defaults = AskConfig()
    return AskConfig(epsilon=defaults.epsilon if args.ask_epsilon is None else args.ask_epsilon,
                     wait_s=defaults.wait_s if args.ask_wait is None else args.ask_wait)


def with_ask(scenario, ask):
    """``scenario`` with asking as the flags say (unchanged without ``--ask``)."""
    return scenario if ask is None else replace(scenario, planner=replace(scenario.planner, ask=ask))
