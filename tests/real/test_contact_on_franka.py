"""The FR3 loop on franky-sim as it ships — joint friction on (frictionloss 0.25–1.14 N·m) — with its
friction identified by `nudgebot calibrate`: nobody there, a push toward another object, a payload
held, in two layouts (a bump and a 20 N lead: tests/real/test_run_on_franka.py). franky-sim reports no external wrench, so contact comes from the momentum
observer less the identified friction band."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from nudgebot.task.actions import Verb, attractor_pose

pytestmark = pytest.mark.slow

# Layout 1: the jar carried over the tray and set down there (FR3 base frame, m).
JAR_TRAY = """
[[objects]]
name = "jar"
category = "A"
position = [0.35, 0.40, 0.10]
{jar_mass}
[[objects]]
name = "tray"
category = "B"
position = [0.50, -0.25, 0.10]
[[objects]]
name = "shelf"
category = "B"
position = [0.55, 0.20, 0.10]
[robot]
holding = "jar"
[planner]
backend = "scripted"
replies = ["# Move ; tray &", "# Place ; tray &"]
[run]
duration_s = 25.0
"""

# Layout 2: the pot put on the counter; a person may want it on the stove, 40 cm away.
COUNTER, STOVE = (0.5, -0.2, 0.15), (0.5, 0.2, 0.15)
POT_COUNTER = f"""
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
[run]
duration_s = 20.0
"""


def run(tmp_path, host: str, scenario: str, calibration) -> tuple[subprocess.CompletedProcess, dict, list[dict]]:
    path = tmp_path / "scenario.toml"
    path.write_text(scenario)
    out = tmp_path / "out"
    done = subprocess.run([sys.executable, "-m", "nudgebot", "run", str(path), "--robot", f"franka:{host}",
                           "--out", str(out), "--calibration", str(calibration)],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    summary = json.loads((out / "summary.json").read_text())
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    return done, summary, events


def types(events: list[dict]) -> list[str]:
    return [e["type"] for e in events]


@pytest.mark.parametrize("layout", ["jar-tray", "pot-counter"])
def test_nobody_there_starts_no_interaction_and_every_action_completes(tmp_path, start_franka_server,
                                                                      fr3_calibration, layout):
    server = start_franka_server()  # joint friction on: franky-sim's default
    scenario = JAR_TRAY.format(jar_mass="") if layout == "jar-tray" else POT_COUNTER
    _, summary, events = run(tmp_path, server.host, scenario, fr3_calibration)
    assert "correction_started" not in types(events)
    assert summary["actions"] and all(a["outcome"] == "succeeded" for a in summary["actions"])
    assert len(summary["actions"]) == (2 if layout == "jar-tray" else 1)
    tared = next(e for e in events if e["type"] == "contact_tared")
    assert tared["on_n"] >= 2.0 and tared["off_n"] <= tared["on_n"]


def test_a_15_n_push_toward_the_stove_is_corrected_within_3_5_s_and_ends_there(tmp_path, start_franka_server,
                                                                              fr3_calibration):
    stove = attractor_pose(Verb.PLACE, np.array(STOVE))[0]  # (3,) m base frame, 40 cm from the counter's
    onset_s = 1.0
    server = start_franka_server(guide_to=stove.tolist(), force_n=15.0, onset_s=onset_s)
    _, summary, events = run(tmp_path, server.host, POT_COUNTER, fr3_calibration)
    assert [(c["from"], c["to"]) for c in summary["corrections"]] == [("place 'counter'", "place 'stove'")]
    detected = next(e["t"] for e in events if e["type"] == "correction_detected")
    assert detected - onset_s <= 3.5  # the guide's onset counts from the first motion command: the first cycle
    assert summary["actions"][-1]["outcome"] == "succeeded"
    assert np.linalg.norm(np.array(summary["ee_position"]) - stove) < 0.06


def test_a_payload_held_is_carried_and_never_read_as_a_person(tmp_path, start_franka_server, fr3_calibration):
    """A 1 kg jar hangs from the hand, its mass in the scenario: the arm carries it and leaves it out of the
    estimate, so no interaction starts and both actions complete. (Untold, its weight reads differently as
    the joints stick and slide, so no bias cancels it: docs/real-arms.md.)"""
    server = start_franka_server(payload_kg=1.0)
    _, summary, events = run(tmp_path, server.host, JAR_TRAY.format(jar_mass="mass_kg = 1.0"), fr3_calibration)
    assert "correction_started" not in types(events)
    assert [a["outcome"] for a in summary["actions"]] == ["succeeded", "succeeded"]
    bias_z = next(e for e in events if e["type"] == "contact_tared")["bias_n"][2]
    assert abs(bias_z) < 2.0
