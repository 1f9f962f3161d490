"""A real arm's 1 kHz loop never waits for a compiled kernel to load: connecting and building the session
load them (numba compiles or reads its cache on a kernel's first call, 0.1-2 s; a cycle has 1 ms)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]

# Run in a process of its own: in the test process earlier tests have loaded the kernels already.
PROBE = """
import json, sys
from nudgebot.belief import compiled
from nudgebot.control import kernel
from nudgebot.robot import friction_kernel
from nudgebot.robot.franka import command_kernel, jacobian
from nudgebot.robot.franka.arm import FrankaRobot
from nudgebot.scenario import scenario_from_mapping
from nudgebot.real.build import build_real_session
from nudgebot.session.build import scenario_planner
from nudgebot.session.config import SessionConfig
from nudgebot.session.events import EventLog

def loaded():
    return {name: len(getattr(module, name).signatures) for module, name in (
        (kernel, "control_step"), (friction_kernel, "contact_step"), (friction_kernel, "external_wrench_into"),
        (friction_kernel, "add_friction_compensation"), (compiled, "update_pass"),
        (jacobian, "ee_state_into"), (command_kernel, "shape_wrench_command"))}

before = loaded()
robot = FrankaRobot(sys.argv[1])
robot.connect()
after_connect = loaded()
scenario = scenario_from_mapping({"objects": [{"name": "pot", "category": "A", "position": [0.5, -0.2, 0.15]}],
                                  "planner": {"backend": "scripted", "replies": ["# Move ; pot &"]}}, name="warm")
session = build_real_session(scenario, robot, EventLog(None), scenario_planner(scenario),
                             config=SessionConfig(belief_worker=False))
print(json.dumps({"before": before, "connected": after_connect, "built": loaded(),
                  "cycles": robot.timing.cycles}))
robot.disconnect()
"""


@pytest.mark.slow
def test_connecting_and_building_load_every_kernel_of_the_cycle(start_franka_server):
    server = start_franka_server()
    done = subprocess.run([sys.executable, "-c", PROBE, server.host], cwd=ROOT, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert not any(report["before"].values())  # nothing loaded by importing alone
    assert all(report["connected"][name] for name in ("contact_step", "external_wrench_into",
                                                      "add_friction_compensation", "ee_state_into",
                                                      "shape_wrench_command"))
    assert all(report["built"].values()) and report["cycles"] == 0  # all before the first control cycle
