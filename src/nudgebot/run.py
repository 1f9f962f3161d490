"""`nudgebot run SCENARIO --out DIR`: one headless session, its events, summary and figures."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from nudgebot.errors import NudgebotError
from nudgebot.events import EventLog
from nudgebot.scenario import Scenario, resolve_scenario


def summarize(session) -> dict:
    """The run's figures, as summary.json holds them."""
    world = session.world
    wall = max(session.wall_time_s, 1e-9)
    latencies = [c["t_detected"] - c["t_push_start"] for c in session.corrections]
    return {
        "scenario": session.scenario.name,
        "backend": getattr(session.planner.backend, "name", "?"),
        "memory": session.planner.memory_mode,
        "actions": session.actions,
        "corrections": session.corrections,
        "correction_latency_s": [round(v, 3) for v in latencies],
        "pushes": [{"to": r.target, "during": r.during, "bump": r.bump, "t_start": round(r.t_start, 3),
                    "t_end": None if r.t_end is None else round(r.t_end, 3),
                    "peak_force_n": round(r.peak_force_n, 2), "impulse_ns": round(r.impulse_ns, 3)}
                   for r in session.human.records],
        "rejected_replies": session.rejected_replies,
        "unreachable": [a.text for a in session.unreachable_actions],
        "holdings": {"robot": world.robot_holding, "human": world.human_holding},
        "ee_position": np.round(session.robot.read().ee_position, 4).tolist(),
        "object_positions": {k: np.round(v, 4).tolist() for k, v in world.positions.items()},
        "sim_time_s": round(session.time_s, 3),
        "wall_time_s": round(session.wall_time_s, 3),
        "real_time_factor": round(session.time_s / wall, 2),
    }


class ProgressLine:
    """One self-overwriting status line on a terminal; silent elsewhere."""

    def __init__(self, stream=sys.stderr) -> None:
        self.stream = stream
        self.enabled = hasattr(stream, "isatty") and stream.isatty()

    def __call__(self, session) -> None:
        if not self.enabled:
            return
        c = session.monitor.confidence.value
        action = session._running.executing.text if session._running else ("thinking…" if session._pending else "idle")
        self.stream.write(f"\r  t {session.time_s:6.1f} s   c {c:4.2f}   {action:<34.34}   "
                          f"corrections {len(session.corrections)}  ")
        self.stream.flush()

    def done(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()


def run_scenario(scenario: Scenario, out_dir: str | Path, seed: int | None = None, plots: bool = False,
                 duration_s: float | None = None, backend_name: str | None = None,
                 memory_mode: str | None = None, progress: bool = True) -> dict:
    """Run a scenario headless; writes events.jsonl, summary.json (and figures) into ``out_dir``."""
    from nudgebot.session_build import build_session

    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise NudgebotError(f"--out {out}: cannot create the folder: {error.strerror}") from None
    events_path = out / "events.jsonl"
    events_path.unlink(missing_ok=True)
    events = EventLog(events_path)
    from nudgebot.planner.history import History

    history = History(out / "history.jsonl")
    session = build_session(scenario, events, seed=seed, backend_name=backend_name, memory_mode=memory_mode,
                            history=history)
    line = ProgressLine() if progress else None
    try:
        session.run(duration_s, until_idle=True, progress=line)
    finally:
        if line is not None:
            line.done()
        summary = summarize(session)
        session.close()
        events.close()
        history.close()
        (out / "summary.json").write_text(json.dumps(summary, indent=2))
        session.trace.save(out / "trace.json")
    if plots:
        from nudgebot.plots import plot_session

        summary["figures"] = [str(p) for p in plot_session(session.trace, summary, out)]
        (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


def _run(args) -> int:
    scenario = resolve_scenario(args.scenario)
    summary = run_scenario(scenario, args.out, seed=args.seed, plots=args.plots, duration_s=args.duration,
                           backend_name=args.backend, memory_mode=args.memory)
    done = sum(a["outcome"] == "succeeded" for a in summary["actions"])
    print(f"{summary['scenario']}: {done}/{len(summary['actions'])} actions completed, "
          f"{len(summary['corrections'])} correction(s), {summary['sim_time_s']:.1f} s simulated in "
          f"{summary['wall_time_s']:.1f} s ({summary['real_time_factor']:.1f}× real time) → {args.out}")
    if summary["unreachable"]:
        print(f"  not offered, out of the arm's reach from its rest pose: {', '.join(summary['unreachable'])}")
    for c in summary["corrections"]:
        print(f"  corrected {c['from']} → {c['to']}: detected {c['t_detected'] - c['t_push_start']:.2f} s after "
              f"the push began; peak {c['peak_force_n']:.1f} N, impulse {c['impulse_ns']:.2f} N·s")
    return 0


def register(subparsers) -> None:
    from nudgebot.planner.backends import BACKEND_NAMES

    parser = subparsers.add_parser("run", help="run a scenario headless in the simulated kitchen")
    parser.add_argument("scenario", help="a scenario TOML file, or a built-in name (e.g. push_to_stove)")
    parser.add_argument("--out", required=True, help="folder for events.jsonl, summary.json and figures")
    parser.add_argument("--seed", type=int, default=None, help="random seed (default: the scenario's)")
    parser.add_argument("--plots", action="store_true", help="also write PNG figures (paper Fig. 3 e–g)")
    parser.add_argument("--duration", type=float, default=None, help="sim seconds (default: the scenario's)")
    parser.add_argument("--backend", choices=sorted(BACKEND_NAMES), default=None,
                        help="planner backend (default: the scenario's)")
    parser.add_argument("--memory", choices=["off", "hint", "override"], default=None)
    parser.set_defaults(func=_run)
