"""The scripts behind the figures the docs report (tools/), each run as the docs run it, at a small size:
each must finish and print what the docs read off it, with the behaviour the docs claim."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def tool(name: str, *args: str, timeout_s: float = 600.0) -> list[str]:
    done = subprocess.run([sys.executable, str(ROOT / "tools" / f"{name}.py"), *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout_s)
    assert done.returncode == 0, f"tools/{name}.py exited {done.returncode}: {done.stderr[-2000:]}"
    return done.stdout.splitlines()


def json_lines(lines: list[str]) -> list[dict]:
    return [json.loads(line) for line in lines if line.startswith("{")]


def test_ranking_table_comes_back_from_the_stored_trials():
    # docs/ranking.md's held-out table, recomputed from docs/ranking/held-out.jsonl
    lines = tool("ranking_dev", "--from", "docs/ranking/held-out.jsonl", "--at", "0.75", "0.5")
    rows = {line.split()[0]: line.split()[1:] for line in lines if line.startswith("  ")}
    assert rows["hint"] == ["95%", "100%", "95%", "100%"]
    assert rows["off"] == ["10%", "25%", "35%", "20%"]
    assert rows["control"] == ["5%", "20%", "35%", "30%"]


@pytest.mark.slow
def test_reach_figure_writes_a_png(tmp_path):
    out = tmp_path / "reach.png"
    tool("reach_figure", "--out", str(out), "--step", "0.15")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_free_move_completes_and_the_feedforward_tracks_closer():
    without, with_ff = json_lines(tool("free_move"))
    assert not without["feedforward"] and with_ff["feedforward"]
    for row in (without, with_ff):
        assert row["outcome"] == "succeeded" and row["interactions"] == 0 and row["corrections"] == 0
    assert with_ff["peak_error_m_s"] < without["peak_error_m_s"]


def test_pair_sweep_completes_its_moves_with_nobody_there():
    *rows, summary = json_lines(tool("pair_sweep", "--pairs", "3", "--per-chain", "3", "--seed", "7"))
    assert len(rows) == summary["pairs"] == 3
    assert summary["completed"] == 3 and summary["stalls"] == 0 and summary["interactions"] == 0
    assert summary["completion_rate"] == 1.0 and summary["within_bound"] == 3
    assert summary["time_s"]["max"] == round(max(r["duration_s"] for r in rows), 2)


@pytest.mark.slow
def test_dense_sweep_corrects_the_push_and_nothing_else():
    *rows, summary = json_lines(tool("dense_sweep", "--seeds", "1", "--first", "3", "--jobs", "1"))
    assert len(rows) == 2
    assert summary["false_corrections"] == 0 and summary["push_layouts"] == 1
    assert summary["corrected_to_the_pushed_neighbour"] == 1


@pytest.mark.slow
def test_reach_grid_quick_points_accepted_are_reached():
    *rows, summary = json_lines(tool("reach_grid", "--quick"))
    assert summary["points"] == len(rows) == 5
    assert summary["accepted"] >= 1 and summary["accepted_reached"] == summary["accepted"]


@pytest.mark.slow
def test_sweep_throughput_runs_both_engines_to_the_same_outcomes(tmp_path):
    (summary,) = json_lines(tool("sweep_throughput", "--pushes", "2", "--bumps", "1", "--workers", "1",
                                 "--out", str(tmp_path)))
    assert summary["cases"] == 3 and summary["same_outcomes"] is True
    assert summary["serial_cases_per_min"] > 0 and summary["ray_cases_per_min"] > 0


@pytest.mark.slow
def test_fr3_trials_write_rows_and_summary(tmp_path):
    (summary,) = json_lines(tool("fr3_trials", "--pushes", "1", "--quiet", "1", "--seed", "0", "--out",
                                 str(tmp_path)))
    rows = [json.loads(line) for line in (tmp_path / "rows.jsonl").read_text().splitlines()]
    assert [r["case"].split("-")[0] for r in rows] == ["push", "quiet"]
    assert json.loads((tmp_path / "summary.json").read_text()) == summary
    assert (tmp_path / "fr3.toml").exists()  # calibrated first, as the docs run it


@pytest.mark.slow
def test_franka_timing_reports_the_scripted_loop():
    (row,) = json_lines(tool("franka_timing", "--seconds", "8", "--planners", "scripted"))
    assert row["planner"] == "scripted" and row["errors"] == 0
    assert row["cycles"] >= 5000  # 8 s of the arm's 1 kHz clock, less start-up


@pytest.mark.slow
def test_co_carry_effort_the_robot_takes_its_share_and_holds_what_is_let_go():
    alone, together, let_go = json_lines(tool("co_carry_effort"))
    assert alone["corrections"] == together["corrections"] == 0
    assert together["mean_lift_n"] < alone["mean_lift_n"] <= alone["pot_weight_n"] + 1.0
    assert let_go["said_at_s"] is not None and let_go["said_at_s"] >= let_go["let_go_at_s"]


@pytest.mark.slow
def test_recording_figure_draws_a_recorded_run(tmp_path):
    pytest.importorskip("rerun", reason="the rerun extra is not installed")
    recording = tmp_path / "x.rrd"
    done = subprocess.run([sys.executable, "-m", "nudgebot", "run", "push_to_stove", "--out", str(tmp_path / "run"),
                           "--duration", "4", "--record", str(recording)], cwd=ROOT, capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr
    out = tmp_path / "recording.png"
    tool("recording_figure", str(recording), "--out", str(out))
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_viewer_screenshot_of_a_running_view(tmp_path):
    import re
    import signal

    view = subprocess.Popen([sys.executable, "-m", "nudgebot", "view", "push_to_stove", "--port", "0", "--no-browser"],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        url = None
        for line in view.stdout:
            found = re.search(r"at (http://\S+)", line)
            if found:
                url = found.group(1)
                break
        assert url is not None, "nudgebot view printed no URL"
        out = tmp_path / "viewer.png"
        (line,) = tool("viewer_screenshot", url, "--out", str(out), "--after", "action_started", "--wait", "180",
                       "--settle", "0.5", "--size", "800x600")
        assert line.startswith(f"{out}: t = ") and "place 'on the counter'" in line
        assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    finally:
        view.send_signal(signal.SIGINT)
        view.wait(timeout=30)


def test_conformal_calibration_comes_back_from_the_stored_rows():
    # docs/asking.md's q̂ at the default ε, recomputed from docs/conformal/calibration.jsonl
    lines = tool("conformal_calibrate", "--from", "docs/conformal/calibration.jsonl", "--epsilon", "0.1")
    rows = {tuple(line.split()[:2]): line.split()[2:] for line in lines if line.startswith("  0.1 ")}
    assert rows[("0.1", "plain")][:2] == ["112", "0.9809"]
    assert rows[("0.1", "hinted")][:2] == ["112", "0.2594"]
    # the package ships exactly these rows' nonconformities, which --ask reads
    from nudgebot.planner.conformal import AskConfig, nonconformity, shipped_calibration, softmax

    stored = [json.loads(line) for line in (ROOT / "docs/conformal/calibration.jsonl").read_text().splitlines()]
    plain = [round(nonconformity(softmax(r["scores"]), r["wanted"]), 6) for r in stored if not r["hinted"]]
    assert list(shipped_calibration().scores["plain"]) == plain
    assert shipped_calibration().q_hat(AskConfig().epsilon, hinted=False) == pytest.approx(0.9809, abs=1e-4)
