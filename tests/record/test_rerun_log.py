"""`nudgebot run … --record FILE.rrd`: written, then read back with Rerun's SDK."""

from __future__ import annotations

import sys

import numpy as np
import pytest

import nudgebot.headless  # noqa: F401 - imported here, not under a test's captured stderr
from nudgebot import cli
from nudgebot.record.arm_model import iiwa_model


def test_without_rerun_record_is_one_line_and_exit_2(monkeypatch, capsys, tmp_path):
    monkeypatch.setitem(sys.modules, "rerun", None)   # as if the extra were not installed
    code = cli.main(["run", "push_to_stove", "--out", str(tmp_path / "out"), "--record", str(tmp_path / "x.rrd")])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("nudgebot: error: --record needs Rerun") and err.count("\n") == 1
    assert not (tmp_path / "out" / "events.jsonl").exists()     # refused before anything ran


def test_a_record_file_must_be_rrd(capsys, tmp_path):
    pytest.importorskip("rerun", reason="the rerun extra is not installed")
    assert cli.main(["run", "push_to_stove", "--out", str(tmp_path), "--record", str(tmp_path / "x.json")]) == 2
    assert "expected a file name ending in .rrd" in capsys.readouterr().err


@pytest.mark.slow
def test_push_to_stove_is_recorded_with_pose_belief_scalars_and_events_over_time(capsys, tmp_path):
    pytest.importorskip("rerun", reason="the rerun extra is not installed")
    from nudgebot.record.rerun_read import recorded_columns

    path = tmp_path / "x.rrd"
    assert cli.main(["run", "push_to_stove", "--out", str(tmp_path / "out"), "--record", str(path)]) == 0
    capsys.readouterr()
    columns = recorded_columns(path)
    # every event, as text at its time, the correction among them
    events = columns["/events"]
    texts = [row[0] for row in events["TextLog:text"]]
    assert texts[0].startswith("session_started") and texts[-1].startswith("session_ended")
    assert any(t.startswith("correction_detected") and "on the stove" in t for t in texts)
    assert events["sim_time"] == sorted(events["sim_time"])
    # the scalars at the trace's 50 Hz (from 1 kHz), the confidence falling while the person pushes
    confidence = columns["/scalars/confidence"]
    times, values = np.array(confidence["sim_time"]), np.array([v[0] for v in confidence["Scalars:scalars"]])
    assert np.allclose(np.diff(times), 0.02, atol=1e-6)
    assert values.max() == pytest.approx(1.0, abs=0.05) and values.min() < 0.5
    for name in ("damping_ns_m", "resample_rate", "force_n", "ee_x_m", "ee_y_m", "ee_z_m"):
        assert len(columns[f"/scalars/{name}"]["Scalars:scalars"]) == len(times), name
    assert max(v[0] for v in columns["/scalars/force_n"]["Scalars:scalars"]) > 5.0     # the push
    # the arm: its model's geoms once, each body's pose ~20 times a sim second
    arm = iiwa_model()
    shapes = [e for e in columns if e.startswith("/world/arm/") and "/geom" in e]
    assert len(shapes) == len(arm.geoms)
    link7 = columns["/world/arm/iiwa_link7"]
    duration = times[-1]
    assert len(link7["sim_time"]) == pytest.approx(20 * duration, rel=0.1)
    ee = np.array([row[0] for row in columns["/world/ee"]["Transform3D:translation"]])
    path_xy = np.array([[x[0] for x in columns[f"/scalars/ee_{a}_m"]["Scalars:scalars"]] for a in "xy"]).T
    assert np.linalg.norm(ee[-1, :2] - path_xy[-1]) < 0.02      # the sampled pose and the trace agree
    # the belief: particles at the same ~20 Hz, and mass per object
    particles = columns["/world/belief/particles"]
    assert len(particles["sim_time"]) == len(link7["sim_time"])
    assert all(len(p) > 10 for p in particles["Points3D:positions"])
    stove = [v[0] for v in columns["/mass/on\\ the\\ stove"]["Scalars:scalars"]]
    assert max(stove) > 0.5      # the belief moved to the stove while the person pushed


def test_the_viewer_records_what_it_shows(tmp_path):
    pytest.importorskip("rerun", reason="the rerun extra is not installed")
    from nudgebot.record.rerun_log import Recording
    from nudgebot.record.rerun_read import recorded_columns
    from nudgebot.scenario import resolve_scenario
    from nudgebot.viewer.runner import SimRunner

    path = tmp_path / "view.rrd"
    runner = SimRunner(resolve_scenario("push_to_stove"), recording=Recording(path, iiwa_model()))
    runner.start()
    try:
        version = 0
        while True:   # until a second of sim time has been published
            version, state = runner.wait_state(version, 5.0)
            if state is not None and state["snapshot"]["t"] >= 1.0:
                break
    finally:
        runner.stop()
    columns = recorded_columns(path)
    texts = [row[0] for row in columns["/events"]["TextLog:text"]]
    assert texts[0].startswith("session_started") and texts[-1].startswith("session_ended")
    samples = columns["/world/arm/iiwa_link7"]["sim_time"]
    assert len(samples) >= 5 and samples == sorted(samples)           # the published states, ~20 Hz of wall time
    trace = columns["/scalars/confidence"]["sim_time"]
    assert trace[0] == 0.0 and trace[-1] >= 1.0 - 0.02


@pytest.mark.slow
def test_a_demo_records_its_episodes(capsys, tmp_path):
    pytest.importorskip("rerun", reason="the rerun extra is not installed")
    from nudgebot.record.rerun_read import recorded_columns

    path = tmp_path / "demo.rrd"
    args = ["demo", "--backend", "scripted", "--reply", "# Pick ; cooking pot &", "--episodes", "1", "--steps", "1",
            "--out", str(tmp_path / "out"), "--no-plots", "--record", str(path)]
    assert cli.main(args) == 0
    capsys.readouterr()
    columns = recorded_columns(path)
    texts = [row[0] for row in columns["/events"]["TextLog:text"]]
    assert any(t.startswith("action_completed") and "cooking pot" in t for t in texts)
    assert len(columns["/world/belief/particles"]["sim_time"]) > 20


def test_record_is_refused_with_compare_memory(capsys, tmp_path):
    code = cli.main(["demo", "--compare-memory", "--out", str(tmp_path), "--record", str(tmp_path / "x.rrd")])
    assert code == 2 and "--record: not with --compare-memory" in capsys.readouterr().err
