"""Randomized FR3 trials on franky-sim with its joint friction on (nudgebot.experiments.fr3_trials).

    python tools/fr3_trials.py --pushes 20 --quiet 10 --seed 0 --out runs/fr3-trials

Calibrates franky-sim's FR3 first (``nudgebot calibrate``, unless ``--calibration FILE``), then runs each
case against a server of its own (tests/robot/franka_server.py, on 127.0.0.50 and up), one after the
other in real time; one JSON row per case in OUT/rows.jsonl as it ends, the rates in OUT/summary.json
and on stdout.
"""

from __future__ import annotations

import argparse
import contextlib
import itertools
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

from nudgebot.experiments.fr3_trials import fr3_case, run_fr3_case, summarize_fr3

SERVER = Path(__file__).resolve().parents[1] / "tests" / "robot" / "franka_server.py"
_hosts = (f"127.0.0.{n}" for n in itertools.cycle(range(50, 250)))


@contextlib.contextmanager
def franky_sim(extra: list[str]):
    """A franky-sim FR3 (friction on) with the guide's arguments ``extra``; yields its host."""
    host = next(_hosts)
    process = subprocess.Popen([sys.executable, str(SERVER), "--host", host, *extra], stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True)
    try:
        line = process.stdout.readline()
        if f"listening on {host}" not in line:
            raise RuntimeError(f"franka_server.py on {host}: {line}{process.stdout.read()[-2000:]}")
        yield host
    finally:
        process.send_signal(signal.SIGTERM)
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pushes", type=int, default=20)
    parser.add_argument("--quiet", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--calibration", type=Path, default=None)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    calibration = args.calibration
    if calibration is None:
        calibration = args.out / "fr3.toml"
        with franky_sim([]) as host:
            subprocess.run([sys.executable, "-m", "nudgebot", "calibrate", "--robot", f"franka:{host}", "--out",
                            str(calibration), "--duration", "10"], check=True, capture_output=True, text=True)
    cases = [fr3_case("push", i, args.seed) for i in range(args.pushes)]
    cases += [fr3_case("quiet", i, args.seed) for i in range(args.quiet)]
    rows, start = [], time.monotonic()
    with open(args.out / "rows.jsonl", "w") as log:
        for n, case in enumerate(cases, 1):
            row = run_fr3_case(case, franky_sim, calibration)
            rows.append(row)
            log.write(json.dumps(row) + "\n")
            log.flush()
            print(f"[{n}/{len(cases)}] {row['case']}: {row['outcome']}", file=sys.stderr, flush=True)
    summary = {**summarize_fr3(rows), "seed": args.seed, "wall_time_s": round(time.monotonic() - start, 1)}
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
