"""`nudgebot view` without a scenario: the cooking task, its simulated person, and a script that finishes."""

from __future__ import annotations

from dataclasses import replace

import pytest
from viewer_wait import event_log, event_types, wait_for

from nudgebot import cli
from nudgebot.scenario import PlannerSettings
from nudgebot.sim.task_person import cooking_scenario, cooking_session
from nudgebot.viewer.runner import SimRunner
from nudgebot.viewer.server import ViewerServer


def _with_view_command(monkeypatch) -> None:
    if "nudgebot.commands.view" not in cli.COMMAND_MODULES:   # until the lead registers the command
        monkeypatch.setattr(cli, "COMMAND_MODULES", cli.COMMAND_MODULES + ("nudgebot.commands.view",))


@pytest.mark.slow
def test_on_the_cooking_task_the_person_corrects_and_a_finished_script_is_not_a_planner_failure():
    # one wrong reply: the person wants the pot first, pushes the robot there, and then the script is done
    scripted = replace(cooking_scenario(), planner=PlannerSettings(backend="scripted",
                                                                  replies=("# Pick ; gallon of water &",)))
    runner = SimRunner(scripted, build=cooking_session)
    runner.start()
    try:
        wait_for(lambda: "planner_error" in event_types(runner), timeout_s=90,
                 what="the corrected action to end and the script to run out", explain=lambda: event_log(runner))
        events = runner.events_since(0)
        corrections = [e for e in events if e["type"] == "correction_detected"]
        assert [(c["from"], c["to"]) for c in corrections] == [("pick 'gallon of water'", "pick 'cooking pot'")]
        assert any(e["type"] == "action_completed" and e["action"] == "pick 'cooking pot'" for e in events)
        (finished,) = [e for e in events if e["type"] == "planner_error"]
        assert finished["finished"] is True
        assert finished["error"] == "the script finished: its one reply used, no replies left; holding"
    finally:
        runner.stop()


def test_a_planner_that_fails_is_not_reported_as_finished(carry_pot):
    # a reply for every attempt (the first and two retries), none of them valid
    broken = replace(carry_pot, planner=replace(carry_pot.planner, replies=("# Fly ; to the moon &",) * 3))
    runner = SimRunner(broken)
    runner.start()
    try:
        wait_for(lambda: "planner_error" in event_types(runner), what="the planner to give up",
                 explain=lambda: event_log(runner))
        error = next(e for e in runner.events_since(0) if e["type"] == "planner_error")
        assert error["finished"] is False and error["error"].startswith("no valid action after 3 attempt(s)")
    finally:
        runner.stop()


@pytest.mark.slow
def test_the_default_view_runs_the_cooking_task_past_its_first_action(monkeypatch, capsys):
    pytest.importorskip("llama_cpp", reason="llama-cpp-python is not installed")
    _with_view_command(monkeypatch)
    runners: list[SimRunner] = []
    start = SimRunner.start

    def recording_start(self) -> None:
        runners.append(self)
        start(self)

    def until_the_second_decision(self) -> None:   # the operator watches, then presses Ctrl-C
        runner = runners[0]

        def second_reply_after_an_action():
            events = runner.events_since(0)
            done = [i for i, e in enumerate(events) if e["type"] == "action_completed"]
            return done and any(e["type"] == "planner_reply" for e in events[done[0]:])

        wait_for(second_reply_after_an_action, timeout_s=400, what="a decision after the first action",
                 explain=lambda: event_log(runner))
        raise KeyboardInterrupt

    monkeypatch.setattr(SimRunner, "start", recording_start)
    monkeypatch.setattr(ViewerServer, "serve_forever", until_the_second_decision)
    assert cli.main(["view", "--port", "0", "--no-browser"]) == 0
    out = capsys.readouterr().out
    assert "nudgebot view: cooking_beans with the local planner at http://127.0.0.1:" in out
    assert "planner_error" not in event_types(runners[0])
