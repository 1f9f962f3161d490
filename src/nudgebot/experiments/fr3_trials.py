"""Randomized FR3 trials on franky-sim as it ships (joint friction on): pushes and runs with nobody there.

Case ``push-i`` and ``quiet-i`` come from the seed and ``i`` alone. Each is a random layout of one held
item and 3–4 places (category B) at 0.35–0.62 m from the base, −60°…60° around it, 0.05–0.2 m high,
at least 0.15 m apart, every place's attractors within the FR3's reach:

- a push case plans ``place`` at the first place; a person (the test server's guide: a bounded
  spring toward a point) leads the hand from 0.5–1.5 s with 8–20 N toward the place attractor of
  another place at least 0.2 m away. It passes if the correction goes to that place and the arm ends
  within 5 cm of its attractor;
- a quiet case plans ``move`` over the first place and then ``place`` there; it passes if both
  complete and no interaction starts.

Each case runs ``nudgebot run … --robot franka:HOST --calibration FILE`` against a server of its own
(``server(extra_args) -> host``, a context manager the caller provides: the server script is the
test suite's), in real time.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import tempfile
from contextlib import AbstractContextManager
from pathlib import Path
from typing import Callable

import numpy as np

from nudgebot.robot.franka.reach import why_fr3_unreachable
from nudgebot.task.actions import Verb, attractor_pose

__all__ = ["fr3_case", "run_fr3_case", "summarize_fr3"]


def _layout(rng: np.random.Generator) -> list[tuple[float, float, float]]:
    while True:
        places = []
        for _ in range(200):
            radius, angle, z = rng.uniform(0.35, 0.62), math.radians(rng.uniform(-60.0, 60.0)), rng.uniform(0.05, 0.2)
            p = (round(radius * math.cos(angle), 3), round(radius * math.sin(angle), 3), round(z, 3))
            if all(math.dist(p, q) >= 0.15 for q in places) and all(
                    why_fr3_unreachable(attractor_pose(verb, np.array(p))[0]) is None for verb in (Verb.MOVE, Verb.PLACE)):
                places.append(p)
            if len(places) == int(rng.integers(3, 5)):
                return places


def fr3_case(kind: str, index: int, seed: int = 0) -> dict:
    """The case ``kind``-``index`` (``kind``: "push" or "quiet") of ``seed``: its scenario text and the
    test server's arguments."""
    rng = np.random.default_rng([seed, 0 if kind == "push" else 1, index])
    places = _layout(rng)
    objects = "".join(f'[[objects]]\nname = "place {i}"\ncategory = "B"\nposition = {list(p)}\n'
                      for i, p in enumerate(places))
    objects += '[[objects]]\nname = "item"\ncategory = "A"\nposition = [0.4, 0.0, 0.1]\n[robot]\nholding = "item"\n'
    case = {"case": f"{kind}-{index}", "places": places}
    if kind == "quiet":
        replies = '["# Move ; place 0 &", "# Place ; place 0 &"]'
        case["server"] = []
    else:
        start = attractor_pose(Verb.PLACE, np.array(places[0]))[0]
        far = [i for i, p in enumerate(places[1:], 1)
               if np.linalg.norm(attractor_pose(Verb.PLACE, np.array(p))[0] - start) >= 0.2]
        if not far:
            return fr3_case(kind, index + 1000, seed)  # every place near the planned one: another layout
        target = int(rng.choice(far))
        aim = attractor_pose(Verb.PLACE, np.array(places[target]))[0]
        force, onset = round(float(rng.uniform(8.0, 20.0)), 1), round(float(rng.uniform(0.5, 1.5)), 2)
        replies = '["# Place ; place 0 &"]'
        case.update(target=f"place 'place {target}'", aim=aim.round(4).tolist(), force_n=force, onset_s=onset,
                    server=["--guide-to", *map(str, aim.round(4).tolist()), "--force", str(force), "--onset", str(onset)])
    case["scenario"] = f'{objects}[planner]\nbackend = "scripted"\nreplies = {replies}\n[run]\nduration_s = 25.0\n'
    return case


def run_fr3_case(case: dict, server: Callable[[list[str]], AbstractContextManager[str]], calibration: Path,
                 folder: Path | None = None) -> dict:
    """Run ``case`` and return its row: the outcome and what it is judged on."""
    with tempfile.TemporaryDirectory(dir=folder) as tmp:
        path = Path(tmp) / "scenario.toml"
        path.write_text(case["scenario"])
        out = Path(tmp) / "out"
        with server(case["server"]) as host:
            done = subprocess.run([sys.executable, "-m", "nudgebot", "run", str(path), "--robot", f"franka:{host}",
                                   "--out", str(out), "--calibration", str(calibration)],
                                  capture_output=True, text=True, timeout=300)
        row = {"case": case["case"], "returncode": done.returncode}
        if done.returncode != 0:
            return {**row, "outcome": "error", "error": done.stderr.strip().splitlines()[-1:]}
        summary = json.loads((out / "summary.json").read_text())
        events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
        trace = json.loads((out / "trace.json").read_text())
    started = sum(e["type"] == "correction_started" for e in events)
    outcomes = [a["outcome"] for a in summary["actions"]]
    row.update(interactions=started, actions=outcomes, corrections=[c["to"] for c in summary["corrections"]],
               slow_cycles=summary["control"]["slow_cycles"], cycles=summary["control"]["cycles"])
    if case["case"].startswith("quiet"):
        row["outcome"] = "ok" if started == 0 and outcomes == ["succeeded", "succeeded"] else "disturbed"
        return row
    final = float(np.linalg.norm(np.array(summary["ee_position"]) - np.array(case["aim"])))
    detected = [e["t"] for e in events if e["type"] == "correction_detected"]
    onset = case["onset_s"]  # the guide's onset counts from the first motion command: the session's first cycle
    item = case["target"].split("'")[1]
    mass = [(row_[0], m[trace["objects"].index(item)]) for row_, m in zip(trace["rows"], trace["mass"]) if m]
    crossed = next((t for t, m in mass if t >= onset and m > 0.5), None)
    row.update(force_n=case["force_n"], final_error_m=round(final, 4),
               mass_after_onset_s=None if crossed is None else round(crossed - onset, 3),
               commit_after_onset_s=round(detected[0] - onset, 3) if detected else None)
    right = row["corrections"][-1:] == [case["target"]]
    row["outcome"] = "corrected" if right and final < 0.05 else ("wrong_target" if row["corrections"] else "missed")
    return row


def summarize_fr3(rows: list[dict]) -> dict:
    """Rates over the rows: pushes corrected, quiet runs undisturbed, commit latency after the onset."""
    pushes = [r for r in rows if r["case"].startswith("push")]
    quiet = [r for r in rows if r["case"].startswith("quiet")]
    def spread(key: str) -> dict:
        values = sorted(r[key] for r in pushes if r.get(key) is not None)
        return {"median": values[len(values) // 2] if values else None, "max": values[-1] if values else None,
                "n": len(values)}

    return {"pushes": len(pushes), "corrected": sum(r["outcome"] == "corrected" for r in pushes),
            "quiet": len(quiet), "undisturbed": sum(r["outcome"] == "ok" for r in quiet),
            "errors": sum(r["outcome"] == "error" for r in rows),
            "mass_after_onset_s": spread("mass_after_onset_s"), "commit_after_onset_s": spread("commit_after_onset_s")}
