import json
import math
import subprocess
import sys

import pytest


def nudgebot(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "nudgebot", *args], capture_output=True, text=True, timeout=timeout)


def test_bad_scenario_file_is_one_line_on_stderr_and_exit_2(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('scene = "kitchen"\n[[human.push]]\nwhen = "move \'beans\'"\nto = "on the moon"\n')
    result = nudgebot("run", str(path), "--out", str(tmp_path / "out"))
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "on the moon" in result.stderr
    assert "Traceback" not in result.stderr


def test_malformed_toml_is_one_line_and_exit_2(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("scene = [\n")
    result = nudgebot("run", str(path), "--out", str(tmp_path / "out"))
    assert result.returncode == 2 and "invalid TOML" in result.stderr and result.stderr.count("\n") == 1


@pytest.mark.slow
def test_run_writes_events_summary_and_figures(tmp_path):
    out = tmp_path / "out"
    result = nudgebot("run", "push_to_stove", "--out", str(out), "--plots")
    assert result.returncode == 0, result.stderr
    summary = json.loads((out / "summary.json").read_text())
    for key in ("actions", "corrections", "rejected_replies", "holdings", "ee_position", "object_positions",
                "sim_time_s", "wall_time_s", "real_time_factor"):
        assert key in summary
    assert summary["corrections"][0]["to"] == "place 'on the stove'"
    assert summary["sim_time_s"] > 1.0 and summary["wall_time_s"] > 0
    assert summary["real_time_factor"] == pytest.approx(summary["sim_time_s"] / summary["wall_time_s"], rel=0.01,
                                                        abs=0.01)  # both rounded
    assert (out / "events.jsonl").stat().st_size > 0
    for name in ("session.png", "correction_1.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_bench_belief_prints_one_json_object():
    result = nudgebot("bench", "belief", "--particles", "200", "--seconds", "0.2", "--json")
    assert result.returncode == 0, result.stderr
    figures = json.loads(result.stdout)
    assert figures["particles"] == 200
    for key in ("nudgebot_hz", "pfilter_hz", "pfilter_per_particle_hz", "ratio", "ratio_vs_per_particle"):
        assert math.isfinite(figures[key]) and figures[key] > 0, key
    # how the rates compare is the benchmark's result (docs/benchmarks.md), not a property of the code
    # each ratio is of the unrounded rates, rounded (to 0.01 and 0.1): it differs from the ratio of the
    # printed rates (rounded to 0.1 Hz, and 0.01 Hz per particle) by at most its own rounding plus theirs
    ours = figures["nudgebot_hz"]
    for ratio, theirs, ratio_rounding, rate_rounding in (
            (figures["ratio"], figures["pfilter_hz"], 0.005, 0.05),
            (figures["ratio_vs_per_particle"], figures["pfilter_per_particle_hz"], 0.05, 0.005)):
        slack = ratio_rounding + 1.01 * (ours / theirs) * (0.05 / ours + rate_rounding / theirs)
        assert abs(ratio - ours / theirs) <= slack


def test_bench_sim_prints_its_figures():
    result = nudgebot("bench", "sim", "--seconds", "0.5", "--json")
    assert result.returncode == 0, result.stderr
    figures = json.loads(result.stdout)
    assert figures["sim_time_s"] == 0.5 and figures["control_hz"] == 1000 and figures["belief"] == "worker process"
    assert figures["real_time_factor"] == pytest.approx(0.5 / figures["wall_time_s"], rel=0.05)  # both rounded
    # the loop's own CPU time and its waits for the worker fit inside its wall time
    assert figures["cpu_time_s"] <= figures["wall_time_s"] + 0.01
    assert 0.0 <= figures["belief_wait_s"] <= figures["wall_time_s"]


def test_usage_errors_exit_2():
    assert nudgebot("bench", "belief", "--particles", "1", "--json").returncode == 2
    assert nudgebot("frobnicate").returncode == 2
    bad_action_time = nudgebot("bench", "planner", "--action-s", "-1")  # refused before any model loads
    assert bad_action_time.returncode == 2 and "action_s: expected 0 to 600 s" in bad_action_time.stderr
    assert len(bad_action_time.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("command", [
    ["run", "{file}", "--out", "{out}"],
    ["demo", "--task", "{file}", "--out", "{out}"],
    ["view", "{file}", "--no-browser", "--port", "0"],
])
@pytest.mark.parametrize("encoding", ["latin-1", "utf-16"])
def test_a_file_that_is_not_utf8_is_one_line_and_exit_2(tmp_path, command, encoding):
    path = tmp_path / "bad.toml"
    path.write_bytes('scene = "kitchen"\n# a café in the kitchen\n'.encode(encoding))
    result = nudgebot(*[part.format(file=path, out=tmp_path / "out") for part in command], timeout=120)
    assert result.returncode == 2, result.stderr
    assert result.stderr.count("\n") == 1 and result.stderr.startswith(f"nudgebot: error: {path}: not UTF-8 text")
    assert "Traceback" not in result.stderr
    assert "http://" not in result.stdout  # the viewer refused the file before serving anything


SCRIPTED_ALL_REJECTED = '''scene = "kitchen"
[planner]
backend = "scripted"
replies = ["# Juggle ; cooking pot &", "# Place ; on the moon &"]
[run]
duration_s = 5.0
'''


def test_a_run_whose_replies_were_all_rejected_exits_3_and_says_why(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(SCRIPTED_ALL_REJECTED)
    result = nudgebot("run", str(path), "--out", str(tmp_path / "out"), timeout=300)
    assert result.returncode == 3, result.stderr
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith("nudgebot: the planner never produced a usable action: "), last
    assert "Juggle" in last or "moon" in last or "no valid action" in last, last


def test_a_run_that_ends_during_its_first_action_exits_0_and_names_it(tmp_path):
    # the planner answered and the arm set off: that is not "the planner never produced an action"
    result = nudgebot("run", "push_to_stove", "--out", str(tmp_path / "out"), "--duration", "1.0", timeout=300)
    assert result.returncode == 0, result.stderr
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["actions"] == [] and summary["running_at_end"] is not None
    assert f"still running when the run ended: {summary['running_at_end']}" in result.stdout


def test_a_run_whose_server_is_unreachable_exits_3(tmp_path):
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]  # nothing listens there once closed
    path = tmp_path / "s.toml"
    path.write_text(f'scene = "kitchen"\n[planner]\nbackend = "openai"\nbase_url = "http://127.0.0.1:{port}/v1"\n'
                    'timeout_s = 2\napi_key_env = "NUDGEBOT_TEST_UNSET_KEY"\n[run]\nduration_s = 8.0\n')
    result = nudgebot("run", str(path), "--out", str(tmp_path / "out"), timeout=300)
    assert result.returncode == 3, result.stderr
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith("nudgebot: the planner never produced a usable action: ") and "cannot reach" in last, last


def test_a_demo_whose_every_decision_failed_exits_3(tmp_path):
    from http_peer import Peer

    with Peer([(500, {"error": {"message": "the model crashed"}}, 0.0)]) as peer:
        result = nudgebot("demo", "--backend", "openai", "--base-url", peer.url, "--model", "m", "--task",
                          "cooking_beans", "--steps", "1", "--episodes", "2", "--episode-time", "20",
                          "--timeout", "2", "--no-plots", "--out", str(tmp_path / "out"), timeout=300)
    assert peer.requests >= 3
    assert result.returncode == 3, (result.stdout[-2000:], result.stderr)
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith("nudgebot: the planner never produced a usable action (episode 1: the planner failed "
                           "3 times in a row"), last
    assert "HTTP 500" in last and "the model crashed" in last, last
    assert "0/1 episode(s) completed the task" in result.stdout  # it stopped after the first: the rest would fail alike
