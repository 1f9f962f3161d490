"""A scenario run headless in the simulated kitchen: events.jsonl, history.jsonl, summary.json, trace.json
and, on request, figures in one folder."""

from __future__ import annotations

import json
from pathlib import Path

from nudgebot.errors import NudgebotError
from nudgebot.scenario import Scenario
from nudgebot.session.events import EventLog
from nudgebot.session.progress import ProgressLine
from nudgebot.session.summary import summarize


def run_scenario(scenario: Scenario, out_dir: str | Path, seed: int | None = None, plots: bool = False,
                 duration_s: float | None = None, backend_name: str | None = None,
                 memory_mode: str | None = None, progress: bool = True) -> dict:
    """Run a scenario headless; writes events.jsonl, summary.json (and figures) into ``out_dir``."""
    from nudgebot.sim.build import build_session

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
        from nudgebot.experiments.plots import plot_session

        summary["figures"] = [str(p) for p in plot_session(session.trace, summary, out)]
        (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary
