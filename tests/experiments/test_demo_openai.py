"""`nudgebot demo --backend openai` end to end through a real OpenAI-compatible server.

The server is the README's `nudgebot serve-model` (llama-cpp-python's server on the
embedded SmolLM2), started by ``tests/conftest.py``.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # a model server and whole episodes through it

def _demo(url: str, out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "nudgebot", "demo", "--backend", "openai", "--base-url", url,
            "--model", "smollm2", "--out", str(out), "--no-plots", "--timeout", "600", "--max-tokens", "64",
            # the robot holds while the model thinks, in sim time too: a CPU server on a busy machine
            # may think for minutes in all
            "--episode-time", "1500", *extra]


def _interactions(out: Path) -> list[dict]:
    lines = (out / "history.jsonl").read_text().splitlines() if (out / "history.jsonl").exists() else []
    return [record for record in map(json.loads, filter(str.strip, lines)) if record["type"] == "interaction"]


def test_an_episode_completes_with_every_decision_from_the_server(model_server, tmp_path):
    # the task's first two steps (pick the pot, put it on the stove): the server path, not the whole task,
    # is under test, and a generating CPU model takes tens of seconds per decision on a loaded machine
    result = subprocess.run(_demo(model_server.url, tmp_path, "--episodes", "1", "--steps", "2"),
                            capture_output=True, text=True, timeout=2400)
    assert result.returncode == 0, result.stderr[-2000:]
    summary = json.loads((tmp_path / "summary.json").read_text())
    episode = summary["episodes"][0]
    assert summary["backend"] == "openai"
    assert episode["completed"], episode["ended_because"]
    assert episode["ends_as_planned"]
    decided = [record for record in _interactions(tmp_path) if record["action"] is not None]
    assert decided
    for record in decided:       # every decision came from the server, as JSON under its grammar
        assert record["source"] == "llm" and record["backend"] == "openai"
        assert record["meta"]["server"] == model_server.url and record["meta"]["model"] == "smollm2"
        assert record["meta"]["json_parsed"] is True
    assert "1/1 episode(s) completed the task" in result.stdout


def test_a_server_that_dies_mid_run_ends_the_run_with_the_report_written(start_model_server, tmp_path):
    server = start_model_server()
    process = subprocess.Popen(_demo(server.url, tmp_path, "--episodes", "2"),
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 600
        while time.monotonic() < deadline and not any(r["action"] for r in _interactions(tmp_path)):
            assert process.poll() is None, process.communicate()[1][-2000:]
            time.sleep(0.2)
        assert any(r["action"] for r in _interactions(tmp_path)), "no decision within 600 s"
        server.process.kill()
        server.process.wait(timeout=30)
        stdout, stderr = process.communicate(timeout=600)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait(timeout=30)
    assert process.returncode == 3, stderr[-2000:]             # no episode completed: not a success
    assert "Traceback" not in stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert len(summary["episodes"]) == 1                       # no second episode against a dead server
    ended = summary["episodes"][0]["ended_because"]
    assert ended.startswith("the planner failed 3 times in a row")
    assert f"the planner server at {server.url} went away" in ended
    assert f"stopping after episode 1: {ended}" in stdout
    assert stderr.strip().splitlines()[-1] == f"nudgebot: no episode completed the task (episode 1: {ended})"
    assert (tmp_path / "report.md").exists()
