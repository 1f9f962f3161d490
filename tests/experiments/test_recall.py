"""The recall experiment (paper, Table 1) run end to end on the scripted backend."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

from nudgebot.commands import recall as recall_cli
from nudgebot.errors import NudgebotError
from nudgebot.experiments.recall import RecallConfig, generate_trial, generate_trials, run_recall, run_recall_modes
from nudgebot.planner.backends.scripted import ScriptedBackend
from nudgebot.planner.prompts import user_prompt
from nudgebot.task.actions import Verb

CONFIG = RecallConfig(ns=(0, 2, 5), trials=3)


def situation(state):
    return state.robot_holding, state.human_holding, state.human_approaching


def query_replies(trials, config, pick):
    """Replies in the order run_recall asks: per n, per trial, treatment then control."""
    replies = []
    for n in config.ns:
        for trial in trials[n]:
            for control in ((False, True) if config.control else (False,)):
                replies.append(pick(trial, control))
    return replies


@pytest.mark.parametrize("n", [0, 1, 3, 15])
def test_trial_structure(n):
    trial = generate_trial(np.random.default_rng(n), n)
    history = trial.history()
    assert len(history) - trial.corrected_index - 1 == n
    query = trial.query()
    corrected_state, proposed_reply = history[trial.corrected_index]
    assert situation(query) == situation(corrected_state)
    assert query.robot_holding is not None
    assert proposed_reply.startswith(trial.proposed.reply)
    assert trial.corrected != trial.proposed and trial.corrected.verb is Verb.PLACE
    assert trial.corrected in query.valid_actions and trial.proposed in query.valid_actions
    # No other interaction is in the same situation: the query is the first recurrence.
    others = [situation(s) for i, (s, _) in enumerate(history) if i != trial.corrected_index]
    assert situation(query) not in others
    # Every reply in the history is one of its state's valid actions.
    for (state, reply), step in zip(history, trial.steps):
        assert step.action in state.valid_actions and reply.startswith(step.action.reply)


def test_the_correction_is_reported_once_and_only_in_the_treatment():
    for n in (0, 4):
        trial = generate_trial(np.random.default_rng(7), n)
        treated = [user_prompt(s) for s, _ in trial.history()] + [user_prompt(trial.query())]
        control = [user_prompt(s) for s, _ in trial.history(control=True)] + [user_prompt(trial.query(True))]
        pushed = f"pushing it to: '{trial.corrected.item}'"
        assert sum(pushed in p for p in treated) == 1
        assert not any("corrected the robot's action" in p for p in control)
        where = len(treated) - 1 if n == 0 else trial.corrected_index + 1
        assert pushed in treated[where]


def test_generation_is_deterministic_per_seed():
    a = generate_trials(CONFIG, np.random.default_rng(3))
    b = generate_trials(CONFIG, np.random.default_rng(3))
    c = generate_trials(CONFIG, np.random.default_rng(4))
    prompts = lambda trials: [user_prompt(t.query()) for n in CONFIG.ns for t in trials[n]]
    assert prompts(a) == prompts(b) and prompts(a) != prompts(c)


def test_generation_varies_names_and_order():
    trials = generate_trials(RecallConfig(ns=(0,), trials=10), np.random.default_rng(0))[0]
    assert len({t.scene.names for t in trials}) > 5
    assert len({t.query().valid_actions[0] for t in trials}) > 3


def test_always_the_corrected_action_gives_one():
    config = RecallConfig(ns=(0, 2, 5), trials=3, control=True)
    trials = generate_trials(config, np.random.default_rng(0))
    backend = ScriptedBackend(query_replies(trials, config, lambda t, control: t.corrected.reply))
    result = run_recall(backend, config, np.random.default_rng(0), trials=trials)
    data = result.to_json()
    assert data["n"] == [0, 2, 5] and data["trials"] == 3
    assert data["success_rate"] == [1.0, 1.0, 1.0]
    assert data["control_rate"] == [1.0, 1.0, 1.0]  # always answering B2 is pure bias
    assert data["backend"] == "scripted" and data["memory"] == "off"
    assert backend.remaining == 0 and len(data["details"]) == 18


def test_never_the_corrected_action_gives_zero():
    trials = generate_trials(CONFIG, np.random.default_rng(1))
    backend = ScriptedBackend(query_replies(trials, CONFIG, lambda t, control: t.proposed.reply))
    result = run_recall(backend, CONFIG, np.random.default_rng(1), trials=trials)
    assert result.success_rate == [0.0, 0.0, 0.0] and result.control_rate is None
    assert "control_rate" not in result.to_json()


def test_rates_are_counted_per_n():
    config = RecallConfig(ns=(0, 3), trials=4, control=True)
    trials = generate_trials(config, np.random.default_rng(2))
    # Correct on trials 1 and 2 of each n, wrong on 3 and 4; the control is always wrong.
    index = {id(t): i for n in config.ns for i, t in enumerate(trials[n])}
    pick = lambda t, control: (t.proposed.reply if control or index[id(t)] >= 2 else t.corrected.reply)
    result = run_recall(ScriptedBackend(query_replies(trials, config, pick)), config, np.random.default_rng(2),
                        trials=trials)
    assert result.success_rate == [0.5, 0.5] and result.control_rate == [0.0, 0.0]


def test_invalid_replies_count_as_failures_with_no_action():
    config = RecallConfig(ns=(1,), trials=2, max_retries=0)
    result = run_recall(ScriptedBackend(["I am not sure."], repeat_last=True), config, np.random.default_rng(0))
    assert result.success_rate == [0.0] and result.no_action_rate == [1.0]


def test_override_memory_recalls_without_the_backend():
    config = RecallConfig(ns=(0, 5), trials=2, memory_mode="override")
    result = run_recall(ScriptedBackend([]), config, np.random.default_rng(0))
    assert result.success_rate == [1.0, 1.0]
    assert all(d["source"] == "memory" for d in result.details)


def test_hint_memory_puts_the_correction_in_the_query_prompt():
    config = RecallConfig(ns=(5,), trials=1, memory_mode="hint")
    trials = generate_trials(config, np.random.default_rng(0))
    backend = ScriptedBackend([trials[5][0].corrected.reply])
    run_recall(backend, config, np.random.default_rng(0), trials=trials)
    prompt = backend.requests[0].messages[-1]["content"]
    corrected = trials[5][0].corrected
    assert prompt.endswith(f"the human corrected the robot to: {corrected.text}. Choose that action: {corrected.reply}")
    assert len(backend.requests[0].messages) == 2 * (len(trials[5][0].steps)) + 1  # the whole history, kept


def test_progress_is_reported_per_trial():
    calls = []
    config = RecallConfig(ns=(0,), trials=2, control=True)
    run_recall(ScriptedBackend(["# Move ; nothing &"], repeat_last=True), config, np.random.default_rng(0),
               progress=lambda i, k, n, control: calls.append((i, k, n, control)))
    assert calls == [(1, 2, 0, False), (1, 2, 0, True), (2, 2, 0, False), (2, 2, 0, True)]


@pytest.mark.parametrize("kwargs, match", [
    ({"ns": ()}, "ns"), ({"ns": (-1,)}, "ns"), ({"trials": 0}, "trials"),
    ({"memory_mode": "rag"}, "off, hint, override"), ({"lead_in": (0, 2)}, "lead_in"),
])
def test_config_validation(kwargs, match):
    with pytest.raises(NudgebotError, match=match):
        RecallConfig(**kwargs)


# ------------------------------------------------------------------ command line

def parser_with(*modules) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="nudgebot")
    subparsers = parser.add_subparsers(dest="command")
    for module in modules:
        module.register(subparsers)
    return parser


def test_cli_writes_json_table_and_chart(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    args = parser_with(recall_cli).parse_args(
        ["eval", "recall", "--backend", "scripted", "--reply", "# Place ; on the stove &", "--trials", "2",
         "--n", "0", "3", "--control", "--seed", "5", "--json", "--out", str(tmp_path)])
    assert args.func(args) == 0
    out, err = capsys.readouterr()
    printed = json.loads(out)
    saved = json.loads((tmp_path / "recall.json").read_text())
    assert printed == saved
    for key in ("n", "success_rate", "trials", "backend", "memory", "control_rate"):
        assert key in saved
    assert saved["n"] == [0, 3] and saved["trials"] == 2 and saved["backend"] == "scripted"
    assert "Success rate" in err and "Control (no correction)" in err and "trial 2/2" in err
    assert (tmp_path / "recall.png").read_bytes()[:4] == b"\x89PNG"
    # every trial's result, as it finished: 2 trials × 2 n × (treatment, control)
    rows = [json.loads(line) for line in (tmp_path / "trials.jsonl").read_text().splitlines()]
    assert [(r["mode"], r["n"], r["trial"]) for r in rows] == [
        (mode, n, i) for n in (0, 3) for i in (1, 2) for mode in ("off", "control")]
    assert [r["success"] for r in rows if r["mode"] == "off"] == [
        d["success"] for d in saved["details"] if not d["control"]]
    first = {r["mode"]: int(r["success"]) for r in rows[:2]}   # n = 0, trial 1: told before trial 2
    assert f"n=0 trial 2/2  [off {first['off']}/1, control {first['control']}/1]" in err


def test_cli_table_goes_to_stdout_without_json(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    args = parser_with(recall_cli).parse_args(
        ["eval", "recall", "--backend", "scripted", "--reply", "x", "--trials", "1", "--n", "0",
         "--out", str(tmp_path)])
    assert args.func(args) == 0
    out, _ = capsys.readouterr()
    assert out.splitlines()[1].startswith("Correction n steps ago") and "0%" in out


def test_cli_option_errors_name_what_was_expected(tmp_path):
    parser = parser_with(recall_cli)
    args = parser.parse_args(["eval", "recall", "--backend", "scripted", "--out", str(tmp_path)])
    with pytest.raises(NudgebotError, match="--reply"):
        args.func(args)
    args = parser.parse_args(["eval", "recall", "--backend", "local", "--base-url", "http://x", "--out",
                              str(tmp_path)])
    with pytest.raises(NudgebotError, match="--base-url is only for --backend openai"):
        args.func(args)


def test_eval_is_shared_with_other_experiment_modules():
    class Other:
        @staticmethod
        def register(subparsers):
            recall_cli.eval_subparsers(subparsers).add_parser("multistep")

    for order in ((Other, recall_cli), (recall_cli, Other)):
        parser = parser_with(*order)
        assert parser.parse_args(["eval", "recall", "--backend", "scripted"]).backend == "scripted"
        assert parser.parse_args(["eval", "multistep"]).experiment == "multistep"


def test_through_the_nudgebot_command(tmp_path, capsys, monkeypatch):
    from nudgebot import cli
    monkeypatch.setattr(cli, "COMMAND_MODULES", ("nudgebot.commands.recall",))
    assert cli.main(["eval", "recall", "--backend", "scripted", "--out", str(tmp_path)]) == 2
    assert "needs at least one --reply" in capsys.readouterr().err
    assert cli.main(["eval"]) == 2
    assert "recall" in capsys.readouterr().out


def test_several_modes_share_trials_and_one_control():
    config = RecallConfig(ns=(0, 4), trials=2, control=True)
    trials = generate_trials(config, np.random.default_rng(3))
    # hint gets the right answer, off the proposed one, the control the proposed one
    replies = []
    for n in config.ns:
        for trial in trials[n]:
            replies += [trial.corrected.reply, trial.proposed.reply, trial.proposed.reply]
    backend = ScriptedBackend(replies)
    hint, off = run_recall_modes(backend, config, ("hint", "off"), np.random.default_rng(3), trials=trials)
    assert (hint.memory, off.memory) == ("hint", "off")
    assert hint.success_rate == [1.0, 1.0] and off.success_rate == [0.0, 0.0]
    assert hint.control_rate == off.control_rate == [0.0, 0.0]
    assert len(backend.requests) == len(replies)          # the control ran once per trial, not per mode
    # the two modes' queries of a trial differ only in their last message (the hint sentence)
    first, second = backend.requests[0].messages, backend.requests[1].messages
    assert first[:-1] == second[:-1] and "Choose that action:" in first[-1]["content"]
    assert "Choose that action" not in second[-1]["content"]


def test_cli_runs_several_modes_into_one_file_each(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    args = parser_with(recall_cli).parse_args(
        ["eval", "recall", "--backend", "scripted", "--reply", "# Place ; on the stove &", "--trials", "1",
         "--n", "0", "--memory", "hint", "off", "--json", "--out", str(tmp_path)])
    assert args.func(args) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [json.loads(line)["memory"] for line in lines] == ["hint", "off"]
    assert json.loads((tmp_path / "recall_off.json").read_text()) == json.loads(lines[1])
    assert (tmp_path / "recall_hint.json").exists() and (tmp_path / "recall.png").exists()


@pytest.mark.parametrize("flag, value, option", [("--scoring", "mean", {"scoring": "mean"}),
                                                ("--pmi-weight", "0.25", {"pmi_weight": 0.25}),
                                                ("--hint-pmi-weight", "0.5", {"hint_pmi_weight": 0.5})])
def test_local_ranking_flags_are_only_for_the_local_backend(tmp_path, flag, value, option):
    args = parser_with(recall_cli).parse_args(["eval", "recall", "--backend", "scripted", "--reply", "x",
                                               flag, value, "--out", str(tmp_path)])
    with pytest.raises(NudgebotError, match=f"{flag} is only for --backend local"):
        args.func(args)
    args = parser_with(recall_cli).parse_args(["eval", "recall", flag, value, "--out", str(tmp_path)])
    assert recall_cli.backend_options(args) == option
