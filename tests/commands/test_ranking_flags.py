"""The local backend's ranking flags: passed through for local, refused for the other backends."""

from __future__ import annotations

import argparse

import pytest

from nudgebot.commands.ranking_flags import add_ranking_flags, ranking_options
from nudgebot.errors import NudgebotError


def parse(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    parser.add_argument("--backend", default="local")
    add_ranking_flags(parser)
    return parser.parse_args(argv)


def test_given_flags_become_local_backend_options():
    assert ranking_options(parse()) == {}
    assert ranking_options(parse("--scoring", "mean", "--hint-pmi-weight", "0")) == {
        "scoring": "mean", "hint_pmi_weight": 0.0}   # 0 is a value, not "not given"


@pytest.mark.parametrize("flag, value", [("--scoring", "total"), ("--pmi-weight", "0.5"),
                                         ("--hint-pmi-weight", "0.5")])
def test_a_flag_for_another_backend_is_refused_by_name(flag, value):
    assert ranking_options(parse("--backend", "openai")) == {}
    with pytest.raises(NudgebotError, match=f"^{flag} is only for --backend local, not openai$"):
        ranking_options(parse("--backend", "openai", flag, value))
