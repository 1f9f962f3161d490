"""A sweep into a folder: rows to ``results.jsonl`` as they arrive, ``summary.json`` for what finished.

``results.jsonl`` is written incrementally (one flushed line per case, in the order the cases finish),
so an interrupted or crashed sweep keeps every finished case; ``summary.json`` is written at the end
whatever happened, Ctrl-C included, for the rows there are.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from nudgebot.errors import NudgebotError
from nudgebot.experiments.sweep.aggregate import summarize_rows
from nudgebot.experiments.sweep.engine import EngineConfig, EngineInfo, Episode, run_cases
from nudgebot.experiments.sweep.episode import run_case_id
from nudgebot.experiments.sweep.progress import SweepProgress


def push_bump_ids(pushes: int, bumps: int) -> list[str]:
    """push-0 … push-(pushes − 1), bump-0 … bump-(bumps − 1)."""
    return [f"push-{i}" for i in range(pushes)] + [f"bump-{i}" for i in range(bumps)]


def _out_dir(out: str | Path) -> Path:
    path = Path(out)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise NudgebotError(f"--out {path}: cannot create the folder: {error.strerror}") from None
    return path


def run_sweep(seed: int, case_ids: list[str], out: str | Path, config: EngineConfig = EngineConfig(),
              episode: Episode = run_case_id, progress_stream=None) -> tuple[dict, list[dict]]:
    """Run the cases, writing ``out/results.jsonl`` and ``out/summary.json``; (summary, rows).

    Ctrl-C stops the workers and ends the sweep with what finished (``summary["interrupted"]``).
    Progress goes to ``progress_stream`` (default: stderr)."""
    folder = _out_dir(out)
    rows: list[dict] = []
    progress = SweepProgress(len(case_ids), progress_stream)
    info = EngineInfo("serial" if config.serial else "ray", 1 if config.serial else (config.workers or 0),
                      config.address)
    interrupted = False
    start = time.perf_counter()
    with open(folder / "results.jsonl", "w") as results:
        def on_row(row: dict) -> None:
            rows.append(row)
            results.write(json.dumps(row) + "\n")
            results.flush()
            progress.case_done(row)

        try:
            info = run_cases(seed, case_ids, on_row, config, episode)
        except KeyboardInterrupt:
            interrupted = True
        finally:
            progress.close()
            summary = summarize_rows(rows, len(case_ids), info, time.perf_counter() - start, interrupted)
            summary["seed"] = seed
            (folder / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary, rows
