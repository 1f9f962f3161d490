"""Control timing of `nudgebot run --robot franka:HOST` against franky-sim's FR3 (docs/real-arms.md).

    python tools/franka_timing.py [--seconds 60] [--planners scripted,local,served]
                                                      [--calibration FILE]

For each planner it starts a simulated FR3 in its own process (tests/robot/franka_server.py, joint
friction on, as franky-sim ships; calibrated by ``nudgebot calibrate`` first unless ``--calibration``),
runs the loop for the given arm-clock seconds with the belief at 100 Hz, and prints the summary's control
timing: cycles, cycles computed in over 0.5 ms, the compute's mean, p50, p99, p99.9 and longest (state
in → command out), the largest gap between states, missed states, libfranka errors, the SCHED_FIFO
priority the loop ran at (0: an ordinary thread) and the machine's load average (1 min) before and after. ``local`` is the embedded model as `nudgebot run` sets it up on a real
arm (in a child process of its own, niced); ``served`` the same model behind `nudgebot serve-model`,
started with `nice -n 10` so that its threads yield the cores to the control loop.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SERVER = ROOT / "tests" / "robot" / "franka_server.py"
TASK = ["# Place ; counter &", "# Pick ; pot &", "# Place ; stove &", "# Pick ; pot &"] * 8
SCENARIO = """
[[objects]]
name = "pot"
category = "A"
position = [0.35, 0.0, 0.15]

[[objects]]
name = "counter"
category = "B"
position = [0.5, -0.2, 0.15]

[[objects]]
name = "stove"
category = "B"
position = [0.5, 0.2, 0.15]

[robot]
holding = "pot"

[planner]
backend = "{backend}"
replies = {replies}
{options}
[run]
duration_s = {seconds}
"""


def wait_for(path: Path, text: str, limit_s: float) -> None:
    deadline = time.monotonic() + limit_s
    while time.monotonic() < deadline:
        if path.exists() and text in path.read_text():
            return
        time.sleep(0.2)
    raise SystemExit(f"{path}: no {text!r} within {limit_s} s")


def served_model(folder: Path, port: int) -> subprocess.Popen:
    log = open(folder / "model.log", "w")
    process = subprocess.Popen(["nice", "-n", "10", sys.executable, "-m", "nudgebot", "serve-model", "--port", str(port)],
                               stdout=log, stderr=subprocess.STDOUT)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        try:
            urllib.request.urlopen(f"http://127.0.0.1:{port}/v1/models", timeout=2).read()
            return process
        except OSError:
            time.sleep(1.0)
    raise SystemExit("the model server did not start")


def calibrate(host: str, folder: Path) -> Path:
    log = folder / "server-calibration.log"
    server = subprocess.Popen([sys.executable, str(SERVER), "--host", host], stdout=open(log, "w"),
                              stderr=subprocess.STDOUT)
    try:
        wait_for(log, "listening on", 120)
        path = folder / "fr3.toml"
        subprocess.run([sys.executable, "-m", "nudgebot", "calibrate", "--robot", f"franka:{host}", "--out", str(path),
                        "--duration", "10"], check=True, capture_output=True)
        return path
    finally:
        server.send_signal(signal.SIGTERM)
        server.wait(timeout=30)


def measure(planner: str, seconds: float, host: str, folder: Path, calibration: Path) -> dict:
    server_log = folder / f"server-{planner}.log"
    server = subprocess.Popen([sys.executable, str(SERVER), "--host", host],
                              stdout=open(server_log, "w"), stderr=subprocess.STDOUT)
    model = None
    try:
        wait_for(server_log, "listening on", 120)
        options, backend = "", planner
        if planner == "served":
            model, backend = served_model(folder, 8031), "openai"
            options = 'base_url = "http://127.0.0.1:8031/v1"\nmodel = "smollm2"\ntimeout_s = 120.0\n'
        scenario = folder / f"{planner}.toml"
        scenario.write_text(SCENARIO.format(backend=backend, replies=json.dumps(TASK), options=options,
                                            seconds=seconds))
        out = folder / planner
        load_before = os.getloadavg()[0]
        done = subprocess.run([sys.executable, "-m", "nudgebot", "run", str(scenario), "--robot", f"franka:{host}",
                               "--out", str(out), "--duration", str(seconds), "--calibration", str(calibration)],
                              capture_output=True, text=True)
        if done.returncode != 0:
            raise SystemExit(f"{planner}: exit {done.returncode}: {done.stderr.strip()}")
        summary = json.loads((out / "summary.json").read_text())
        control = summary["control"]
        return {"planner": planner, "cycles": control["cycles"], "slow_cycles": control["slow_cycles"],
                "within_0.5ms": round(1.0 - control["slow_cycles"] / max(1, control["cycles"]), 5),
                "mean_compute_ms": round(control["total_compute_s"] / max(1, control["cycles"]) * 1e3, 3),
                "p50_compute_ms": round(control["compute_p50_s"] * 1e3, 3),
                "p99_compute_ms": round(control["compute_p99_s"] * 1e3, 3),
                "p99.9_compute_ms": round(control["compute_p999_s"] * 1e3, 3),
                "max_compute_ms": round(control["max_compute_s"] * 1e3, 3),
                "max_gap_ms": round(control["max_gap_s"] * 1e3, 1), "missed_states": control["missed_states"],
                "errors": control["errors"], "loop_priority": control["loop_priority"],
                "load_before": round(load_before, 2), "load_after": round(os.getloadavg()[0], 2),
                "actions": len(summary["actions"]), "ended": summary["ended_because"]}
    finally:
        for process in (model, server):
            if process is not None:
                process.send_signal(signal.SIGTERM)
                process.wait(timeout=30)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--planners", default="scripted,local,served")
    parser.add_argument("--calibration", type=Path, default=None, help="franky-sim's friction (default: calibrate)")
    args = parser.parse_args()
    os.environ.setdefault("PYTHONPATH", str(ROOT / "src"))
    with tempfile.TemporaryDirectory() as tmp:
        calibration = args.calibration or calibrate("127.0.0.89", Path(tmp))
        for i, planner in enumerate(args.planners.split(",")):
            print(json.dumps(measure(planner, args.seconds, f"127.0.0.{90 + i}", Path(tmp), calibration)), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
