"""The local backend's ranking flags, shared by ``nudgebot demo`` and ``nudgebot eval recall``."""

from __future__ import annotations

import argparse
from typing import Any

from nudgebot.errors import NudgebotError

_FLAGS = (("--scoring", "scoring"), ("--pmi-weight", "pmi_weight"), ("--hint-pmi-weight", "hint_pmi_weight"))


def add_ranking_flags(parser: argparse.ArgumentParser) -> None:
    from nudgebot.planner.backends.local import SCORINGS

    parser.add_argument("--scoring", choices=SCORINGS, default=None,
                        help="local backend: how the valid replies are ranked (default: pmi)")
    parser.add_argument("--pmi-weight", type=float, default=None, metavar="λ",
                        help="local backend, pmi scoring: weight of the content-free discount in [0, 1] (default: 0.75)")
    parser.add_argument("--hint-pmi-weight", type=float, default=None, metavar="λ",
                        help="local backend, pmi scoring: λ for a prompt that states a remembered correction "
                             "(default: 0.5)")


def ranking_options(args: argparse.Namespace) -> dict[str, Any]:
    """The ranking flags given, as LocalBackend options; NudgebotError if given for another backend."""
    given = {option: getattr(args, option) for _, option in _FLAGS if getattr(args, option) is not None}
    for flag, option in _FLAGS:
        if option in given and args.backend != "local":
            raise NudgebotError(f"{flag} is only for --backend local, not {args.backend}")
    return given
