"""The demo end to end: real figures in the report and summary; memory carried across episodes."""

import json

import pytest

from nudgebot.experiments.demo import run_demo


@pytest.mark.slow
def test_memory_override_means_episode_2_repeats_none_of_episode_1s_corrections(tmp_path):
    # a planner that always proposes the same wrong action: the person corrects every step
    summary = run_demo(tmp_path, episodes=2, backend_name="scripted", memory="override", steps=3,
                       backend_options={"replies": ["# Move ; in the sink &"], "repeat_last": True},
                       episode_time_s=120, plots=False)
    first, second = summary["episodes"]
    assert first["completed"] and second["completed"]
    assert len(first["corrections"]) == 3
    assert summary["repeated_corrections"] == [[]]
    assert len(second["corrections"]) == 0
    assert first["ends_as_planned"] and second["ends_as_planned"]   # the pot on the stove, hand empty
    assert first["corrected_steps"] == [0, 1, 2] and second["corrected_steps"] == []


@pytest.mark.slow
def test_shortened_demo_on_the_embedded_model_writes_a_real_report(tmp_path):
    pytest.importorskip("llama_cpp")
    summary = run_demo(tmp_path, episodes=1, backend_name="local", memory="hint", steps=2, episode_time_s=150)
    saved = json.loads((tmp_path / "summary.json").read_text())
    assert saved == json.loads(json.dumps(summary))
    episode = saved["episodes"][0]
    assert episode["completed"], episode["ended_because"]
    assert episode["steps_done"] == 2 and episode["ends_as_planned"]
    assert episode["wall_time_s"] > 0 and episode["sim_time_s"] > 1
    assert [a["action"] for a in episode["actions"] if a["outcome"] == "succeeded"][-1] == "place 'on the stove'"
    report = (tmp_path / "report.md").read_text()
    assert "| 1 | yes |" in report and "prompt:" in report and "reply" in report
    assert (tmp_path / "learning_curve.png").read_bytes()[:4] == b"\x89PNG"
    assert (tmp_path / "episode_1.png").exists()
    history = (tmp_path / "history.jsonl").read_text().splitlines()
    assert len(history) >= 2


@pytest.mark.slow
def test_a_backend_that_fails_mid_episode_ends_it_cleanly(tmp_path):
    # two good replies, then the scripted backend has nothing left: every later query fails
    summary = run_demo(tmp_path, episodes=1, backend_name="scripted", memory="off",
                       backend_options={"replies": ["# Pick ; cooking pot &", "# Place ; on the stove &"]},
                       episode_time_s=120, plots=False)
    episode = summary["episodes"][0]
    assert not episode["completed"] and episode["steps_done"] == 2
    assert "the planner gave up" in episode["ended_because"] and "no replies left" in episode["ended_because"]
    assert (tmp_path / "report.md").exists() and (tmp_path / "summary.json").exists()


@pytest.mark.slow
def test_ctrl_c_leaves_a_readable_history_and_a_partial_report(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    process = subprocess.Popen(
        [sys.executable, "-m", "nudgebot", "demo", "--backend", "scripted", "--reply", "# Move ; in the sink &",
         "--repeat-last", "--episodes", "3", "--out", str(tmp_path), "--no-plots"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        # a runner started in the background (a shell's `cmd &`) ignores SIGINT, and its children inherit
        # that: give the child the default action, as a terminal's Ctrl-C would find it
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    history = tmp_path / "history.jsonl"
    while time.monotonic() < deadline and not (history.exists() and history.stat().st_size > 0):
        time.sleep(0.2)
    time.sleep(1.0)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 130
    assert "interrupted" in stderr and "Traceback" not in stderr
    lines = [json.loads(line) for line in history.read_text().splitlines() if line.strip()]
    assert lines
    report = (tmp_path / "report.md").read_text()
    assert "partial" in report
    assert json.loads((tmp_path / "summary.json").read_text())["interrupted"] is True


@pytest.mark.parametrize("flag, value", [("--scoring", "mean"), ("--pmi-weight", "0.5"),
                                         ("--hint-pmi-weight", "0.5")])
def test_local_ranking_flags_are_refused_for_other_backends(tmp_path, flag, value):
    import subprocess
    import sys

    result = subprocess.run([sys.executable, "-m", "nudgebot", "demo", "--backend", "scripted", "--reply",
                             "# Move ; in the sink &", flag, value, "--out", str(tmp_path)],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.strip() == f"nudgebot: error: {flag} is only for --backend local, not scripted"


def test_ctrl_c_while_an_episode_is_being_set_up_is_reported_as_interrupted(tmp_path, monkeypatch):
    import nudgebot.sim.build

    def interrupted_build(*args, **kwargs):
        raise KeyboardInterrupt   # as Ctrl-C lands while MuJoCo compiles the kitchen

    monkeypatch.setattr(nudgebot.sim.build, "build_session", interrupted_build)
    with pytest.raises(KeyboardInterrupt):
        run_demo(tmp_path, episodes=2, backend_name="scripted", memory="off",
                 backend_options={"replies": ["# Move ; in the sink &"], "repeat_last": True}, plots=False)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["interrupted"] is True
    assert [e["ended_because"] for e in summary["episodes"]] == ["interrupted (Ctrl-C)"]
