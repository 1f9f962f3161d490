"""Fuzzing the scenario loader: random bytes and mutated shipped scenarios load or are one
NudgebotError line naming the file, never another exception."""

from __future__ import annotations

import tempfile
import tomllib
from pathlib import Path

from hypothesis import HealthCheck, given, settings

from file_fuzz import check_loader, mutated, raw_variants, toml_text
from nudgebot.scenario import builtin_scenarios, load_scenario

TEXTS = [path.read_text() for path in builtin_scenarios().values()]
DOCUMENTS = [tomllib.loads(text) for text in TEXTS]
FOLDER = Path(tempfile.mkdtemp(prefix="nudgebot-scenario-fuzz-"))
FUZZ = settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@FUZZ
@given(raw_variants(TEXTS))
def test_fuzz_scenario_bytes(data):
    check_loader("scenario (bytes)", load_scenario, FOLDER / "s.toml", data)


@FUZZ
@given(mutated(DOCUMENTS))
def test_fuzz_scenario_mutations(document):
    check_loader("scenario (mutated)", load_scenario, FOLDER / "s.toml", toml_text(document).encode())


def test_the_writer_round_trips_the_shipped_scenarios():
    for document in DOCUMENTS:
        assert tomllib.loads(toml_text(document)) == document
