"""Fuzzing the task loader: random bytes and mutated shipped and example tasks load or are one
NudgebotError line naming the file, never another exception."""

from __future__ import annotations

import tempfile
import tomllib
from pathlib import Path

from hypothesis import HealthCheck, given, settings

from file_fuzz import check_loader, mutated, raw_variants, toml_text
from nudgebot.task.task_file import builtin_tasks, load_task

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "tasks"
TEXTS = [path.read_text() for path in [*builtin_tasks().values(), *sorted(EXAMPLES.glob("*.toml"))]]
DOCUMENTS = [tomllib.loads(text) for text in TEXTS]
FOLDER = Path(tempfile.mkdtemp(prefix="nudgebot-task-fuzz-"))
FUZZ = settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@FUZZ
@given(raw_variants(TEXTS))
def test_fuzz_task_bytes(data):
    check_loader("task (bytes)", load_task, FOLDER / "t.toml", data)


@FUZZ
@given(mutated(DOCUMENTS))
def test_fuzz_task_mutations(document):
    check_loader("task (mutated)", load_task, FOLDER / "t.toml", toml_text(document).encode())


def test_the_fuzzed_tasks_include_the_examples():
    assert len(DOCUMENTS) >= 3 and all(load_task(path) for path in EXAMPLES.glob("*.toml"))
