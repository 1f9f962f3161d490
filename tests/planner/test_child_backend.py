"""A backend in a child process answers as it would in this one (nudgebot.planner.backends.child)."""

from __future__ import annotations

import os

import pytest

from nudgebot.errors import NudgebotError
from nudgebot.planner.backends import create
from nudgebot.planner.backends.base import PlannerRequest
from nudgebot.planner.backends.child import ChildBackend

REQUEST = PlannerRequest("system", ({"role": "user", "content": "what next?"},),
                         ("# Place ; on the stove &", "# Place ; on the counter &"))
REPLIES = ["# Place ; on the stove &", "# Place ; on the counter &"]


def test_a_scripted_backend_in_a_child_gives_the_same_replies_and_says_when_it_is_done():
    here = create("scripted", replies=REPLIES)
    child = ChildBackend("scripted", {"replies": REPLIES})
    try:
        assert not child.immediate and child.finished is None
        for _ in REPLIES:
            assert child.complete(REQUEST).text == here.complete(REQUEST).text
        assert child.finished == here.finished is not None
        with pytest.raises(NudgebotError, match="no replies left"):
            child.complete(REQUEST)
    finally:
        child.close()
    child.close()  # idempotent
    with pytest.raises(NudgebotError, match="closed"):
        child.complete(REQUEST)


def test_bad_options_fail_in_the_child_as_they_would_here():
    with pytest.raises(NudgebotError, match="scripted backend"):
        ChildBackend("scripted", {"replies": REPLIES, "nonsense": 1})
    with pytest.raises(NudgebotError, match="nice"):
        ChildBackend("scripted", {"replies": REPLIES}, nice=40)


def test_the_child_runs_niced_and_its_death_is_an_error_naming_the_exit_code():
    child = ChildBackend("scripted", {"replies": REPLIES}, nice=5)
    try:
        pid = child.pid
        assert os.getpriority(os.PRIO_PROCESS, pid) == min(19, os.getpriority(os.PRIO_PROCESS, 0) + 5)
        os.kill(pid, 9)
        with pytest.raises(NudgebotError, match="exit code|process"):
            child.complete(REQUEST)
    finally:
        child.close()


@pytest.mark.slow
def test_the_embedded_model_in_a_child_ranks_as_it_does_here():
    here = create("local")
    child = ChildBackend("local")
    try:
        assert child.complete(REQUEST).text == here.complete(REQUEST).text
    finally:
        child.close()
        here.close()
