"""Waiting on the viewer's sim, bounded, with what it did in the failure message."""

from __future__ import annotations

import json
import time

import pytest

from nudgebot.viewer.runner import SimRunner

WAIT_S = 30.0              # bound on every wait: a failure, never a hang


def wait_for(condition, timeout_s: float = WAIT_S, what: str = "condition", explain=None):
    """Poll ``condition()`` until it returns something truthy; fail after ``timeout_s``.

    ``explain()``, if given, adds what the sim did to the failure message.
    """
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.05)
    detail = f"\n{explain()}" if explain is not None else ""
    pytest.fail(f"timed out after {timeout_s:.0f} s waiting for {what}{detail}")


def event_log(runner: SimRunner) -> str:
    """The server's events, one short line each (for failure messages)."""
    keys = ("t", "action", "from", "to", "pushed_s", "peak_force_n", "reason", "message")
    return "\n".join(e["type"] + " " + json.dumps({k: e[k] for k in keys if k in e}) for e in runner.events_since(0))


def event_types(runner: SimRunner) -> list[str]:
    return [e["type"] for e in runner.events_since(0)]
