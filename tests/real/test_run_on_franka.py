"""`nudgebot run SCENARIO --robot franka:HOST` against franky-sim's FR3 in its own process: the whole
loop on the libfranka client, a person leading the arm (the server's scripted guide), a bump, a lost
arm, a refused connection, an object out of reach."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from nudgebot.task.actions import Verb, attractor_pose

# FR3 base frame, m. The planner puts the pot on the counter; the person leads the arm to the stove.
COUNTER, STOVE = (0.5, -0.2, 0.15), (0.5, 0.2, 0.15)
SCENARIO = f"""
[[objects]]
name = "pot"
category = "A"
position = [0.35, 0.0, 0.15]

[[objects]]
name = "counter"
category = "B"
position = {list(COUNTER)}

[[objects]]
name = "stove"
category = "B"
position = {list(STOVE)}

[robot]
holding = "pot"

[planner]
backend = "scripted"
replies = ["# Place ; counter &"]

[[human.push]]
when = "place 'counter'"
to = "stove"

[run]
duration_s = 30.0
"""


def place_attractor(position) -> np.ndarray:
    return attractor_pose(Verb.PLACE, np.array(position))[0]


def run(tmp_path, host: str, scenario: str = SCENARIO, *extra: str, timeout_s: float = 600.0):
    path = tmp_path / "scenario.toml"
    path.write_text(scenario)
    out = tmp_path / "out"
    done = subprocess.run([sys.executable, "-m", "nudgebot", "run", str(path), "--robot", f"franka:{host}",
                           "--out", str(out), *extra], capture_output=True, text=True, timeout=timeout_s)
    return done, out


def events_of(out) -> list[dict]:
    return [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]


@pytest.mark.slow
def test_a_person_leading_the_arm_to_the_stove_corrects_the_place(tmp_path, start_franka_server, fr3_calibration):
    stove = place_attractor(STOVE)  # (3,) m base frame
    server = start_franka_server(guide_to=stove.tolist(), force_n=20.0, onset_s=1.0)  # joint friction on
    done, out = run(tmp_path, server.host, SCENARIO, "--calibration", str(fr3_calibration))
    assert done.returncode == 0, done.stderr
    assert "[[human.*]] sections are ignored on a real arm" in done.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert [(c["from"], c["to"]) for c in summary["corrections"]] == [("place 'counter'", "place 'stove'")]
    assert summary["actions"][-1] == {**summary["actions"][-1], "action": "place 'stove'", "outcome": "succeeded"}
    final = np.array(summary["ee_position"])
    assert np.linalg.norm(final - stove) < 0.05
    assert summary["holdings"]["robot"] is None and summary["object_positions"]["pot"] == list(STOVE)
    control = summary["control"]
    # the arm's clock ran over a second under the loop: states answered plus those missed
    assert control["cycles"] > 0 and control["cycles"] + control["missed_states"] > 1000 and control["errors"] == 0
    assert summary["ended_because"] == "the planner has nothing left to do"
    # the belief: mass on the stove above one half soon after the person took the arm
    trace = json.loads((out / "trace.json").read_text())
    t = np.array([row[0] for row in trace["rows"]])
    stove_mass = np.array([m[trace["objects"].index("stove")] for m in trace["mass"]])
    started = next(e["t"] for e in events_of(out) if e["type"] == "correction_started")
    crossed = t[(t >= started) & (stove_mass > 0.5)]
    assert crossed.size and crossed[0] - started < 2.0
    print(f"\nFR3 correction: mass > 0.5 {crossed[0] - started:.2f} s after contact; "
          f"{summary['corrections'][0]}; final error {np.linalg.norm(final - stove) * 100:.1f} cm; control {control}")


@pytest.mark.slow
def test_a_bump_is_no_correction(tmp_path, start_franka_server, fr3_calibration):
    server = start_franka_server(push=[0.0, 20.0, 0.0], onset_s=1.0, duration_s=0.15)  # joint friction on
    done, out = run(tmp_path, server.host, SCENARIO, "--calibration", str(fr3_calibration))
    assert done.returncode == 0, done.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["corrections"] == []
    assert [(a["action"], a["outcome"]) for a in summary["actions"]] == [("place 'counter'", "succeeded")]
    assert np.linalg.norm(np.array(summary["ee_position"]) - place_attractor(COUNTER)) < 0.05


@pytest.mark.slow
def test_a_lost_arm_stops_cleanly_writes_the_summary_and_fails(tmp_path, start_franka_server, stop_franka_server):
    server = start_franka_server()
    path = tmp_path / "scenario.toml"
    path.write_text(SCENARIO)
    out = tmp_path / "out"
    process = subprocess.Popen([sys.executable, "-m", "nudgebot", "run", str(path), "--robot", f"franka:{server.host}",
                                "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = 0
    # the arm is lost mid-control: once the server has seen the loop cycle (an action starts before the
    # first cycle, so its event alone does not say torque control runs)
    while "motion running" not in server.log.read_text():
        deadline += 1
        assert deadline < 1200 and process.poll() is None, process.communicate()
        subprocess.run(["sleep", "0.1"])
    stop_franka_server(server)
    stdout, stderr = process.communicate(timeout=120)
    assert process.returncode == 2
    lines = stderr.strip().splitlines()
    assert lines[-1].startswith("nudgebot: error: FrankaRobot at ") and server.host in lines[-1]
    assert "Traceback" not in stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["ended_because"].startswith("stopped: FrankaRobot at ")
    assert summary["control"]["errors"] >= 1 and summary["control"]["cycles"] > 0


def test_a_refused_connection_is_one_line_and_exit_2(tmp_path, unused_loopback_address):
    done, out = run(tmp_path, unused_loopback_address, timeout_s=120)
    assert done.returncode == 2
    assert done.stderr.strip().count("\n") == 0 and unused_loopback_address in done.stderr
    assert "refused" in done.stderr and not (out / "summary.json").exists()


@pytest.mark.parametrize("where", [[0.72, 0.1, 0.25], [0.7, 0.2, -0.15]], ids=["far and high", "far and low"])
def test_an_object_out_of_the_fr3s_reach_is_named(tmp_path, unused_loopback_address, where):
    scenario = SCENARIO + f'\n[[objects]]\nname = "shelf"\ncategory = "B"\nposition = {where}\n'
    done, _ = run(tmp_path, unused_loopback_address, scenario, timeout_s=120)
    assert done.returncode == 2
    assert "'shelf'" in done.stderr and "outside the FR3's reach" in done.stderr
    assert done.stderr.strip().count("\n") == 0


@pytest.mark.slow
def test_with_a_hand_a_pick_grasps_and_a_place_opens_without_stalling_the_loop(tmp_path, start_franka_server,
                                                                                fr3_calibration):
    server = start_franka_server()  # joint friction on
    scenario = (SCENARIO.replace('[robot]\nholding = "pot"', "[robot]\nhand = true")
                .replace('replies = ["# Place ; counter &"]', 'replies = ["# Pick ; pot &", "# Place ; stove &"]'))
    done, out = run(tmp_path, server.host, scenario, "--calibration", str(fr3_calibration))
    assert done.returncode == 0, done.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert [(a["action"], a["outcome"]) for a in summary["actions"]] == [("pick 'pot'", "succeeded"),
                                                                        ("place 'stove'", "succeeded")]
    assert [r.get("done") for r in summary["hand"]] == ["grasp", "open"]
    assert summary["hand"][1]["width_m"] > 0.07  # open: the fingers apart again
    assert summary["object_positions"]["pot"] == list(STOVE)
    control = summary["control"]
    # the fingers move for 0.5-1 s each: a loop that waited on them would stall that long at once; in their
    # own process they leave the loop's longest gap well under half of it (the bound is the hand's, not
    # the machine's: a loaded machine's gaps stay far shorter than a finger motion)
    assert control["errors"] == 0 and control["max_gap_s"] < 0.25
    print(f"\nFR3 pick and place with the hand: {summary['hand']}; control {control}")
