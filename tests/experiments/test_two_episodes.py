"""`nudgebot tasks`: per task [episode 1, episode 2] with memory off beside hint, and the share of clean
second episodes."""

from __future__ import annotations

import json

import pytest

from nudgebot.cli import main
from nudgebot.experiments.task_gen import TaskGenConfig, generate_task
from nudgebot.experiments.two_episodes import clean_last_episode, report_lines, run_tasks, slug


def _row(name, off, hint, completed=(True, True)):
    def mode(corrections):
        return {"corrections_per_episode": list(corrections), "steps_done_per_episode": [4, 4],
                "completed_per_episode": list(completed), "unaided_share_per_episode": [0.5, 0.25],
                "first_proposal_share_per_episode": [0.5, 1.0], "wall_time_s": 1.0, "interrupted": False}
    return {"task": name, "steps": 4, "folder": slug(name), "modes": {"off": mode(off), "hint": mode(hint)}}


def test_a_clean_last_episode_needs_no_correction_and_a_completed_task():
    rows = [_row("a", (2, 1), (2, 0)), _row("b", (1, 1), (1, 1)), _row("c", (0, 0), (0, 0), completed=(True, False)),
            {"task": "d", "steps": 4, "folder": "d", "modes": {"off": _row("d", (1,), (1,))["modes"]["off"]}}]
    rows[3]["modes"]["off"]["corrections_per_episode"] = [1]   # stopped after one episode: not counted
    assert clean_last_episode(rows, "hint") == {"tasks": 3, "clean": 1, "share": 0.3333}
    assert clean_last_episode(rows, "off") == {"tasks": 3, "clean": 0, "share": 0.0}
    lines = report_lines({"rows": rows, "clean_last_episode": {m: clean_last_episode(rows, m) for m in ("off", "hint")}})
    assert any("| [a](a/report.md) | 4 | [2, 1] | 50%, 25% | 50%, 100% | [2, 0] |" in line for line in lines)
    assert any("steps done" in line for line in lines)   # task c did not complete episode 2
    assert "- memory hint: 1 of 3 tasks (33%) completed episode 2 with no correction." in lines
    assert slug("Generated 0-12") == "generated-0-12"


@pytest.mark.slow
def test_a_scripted_planner_that_replies_each_step_needs_no_correction_in_either_episode(tmp_path):
    task = generate_task(11, 0, TaskGenConfig(steps=(4, 4)))
    replies = [s.wanted.reply for s in task.steps] * 2
    summary = run_tasks(tmp_path, [task], episodes=2, backend_name="scripted", plots=False,
                        backend_options={"replies": replies}, episode_time_s=120.0)
    row = summary["rows"][0]
    for mode in ("off", "hint"):
        assert row["modes"][mode]["corrections_per_episode"] == [0, 0]
        assert row["modes"][mode]["completed_per_episode"] == [True, True]
    assert summary["clean_last_episode"]["hint"] == {"tasks": 1, "clean": 1, "share": 1.0}
    assert [json.loads(line)["task"] for line in (tmp_path / "results.jsonl").read_text().splitlines()] == [task.name]
    assert (tmp_path / row["folder"] / "memory-hint" / "report.md").exists()


def test_the_command_refuses_nothing_to_run(capsys):
    assert main(["tasks", "--out", "unused"]) == 2
    assert "expected --task" in capsys.readouterr().err
