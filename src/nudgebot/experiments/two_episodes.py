"""`nudgebot tasks`: run each of many tasks for two episodes, with memory off and with the memory
hint, and report per task [episode 1, episode 2] corrections, right unaided and right at first
proposal.

The tasks are named task files (the cooking task, ``examples/tasks``) and generated ones
(:mod:`nudgebot.experiments.task_gen`). Each task is one
:func:`~nudgebot.experiments.compare_memory.run_compare_memory` into ``OUT/<k>-<slug>``, so its two
reports sit beside the summary. ``OUT/results.jsonl`` gets one row per task as it finishes (a run
cut short keeps what finished); ``OUT/summary.json`` and ``OUT/report.md`` the table and, per memory
mode, the share of tasks whose last episode needed no correction.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

from nudgebot.errors import NudgebotError
from nudgebot.experiments.compare_memory import COMPARED_MODES
from nudgebot.experiments.report import share
from nudgebot.task.task_file import Task


def slug(name: str) -> str:
    """A folder name for a task name: lowercase words joined by dashes."""
    return re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-") or "task"


def task_row(task: Task, comparison: dict) -> dict:
    """One task's row from its :func:`~nudgebot.experiments.compare_memory.comparison`."""
    modes = {}
    for row in comparison["rows"]:
        modes[row["memory"]] = {key: row[key] for key in (
            "corrections_per_episode", "steps_done_per_episode", "completed_per_episode",
            "unaided_share_per_episode", "first_proposal_share_per_episode", "wall_time_s", "interrupted")}
        modes[row["memory"]]["effort_per_episode"] = [effort_text(e) for e in row.get("human_effort_per_episode", [])]
        modes[row["memory"]]["asking_per_episode"] = row.get("asking_per_episode", [])
    return {"task": task.name, "steps": len(task.steps), "modes": modes}


def effort_text(effort: dict) -> dict:
    """An episode's effort of the person: pushes, impulse (N·s), time in contact (s)."""
    return {"pushes": effort.get("pushes", 0), "impulse_ns": effort.get("impulse_ns", 0.0),
            "contact_s": effort.get("contact_s", 0.0)}


def clean_last_episode(rows: list[dict], mode: str) -> dict:
    """Of the rows with ``mode`` run to its last episode, how many needed no correction in it."""
    ran = [r["modes"][mode] for r in rows if mode in r["modes"] and len(r["modes"][mode]["corrections_per_episode"]) > 1]
    clean = sum(1 for m in ran if m["corrections_per_episode"][-1] == 0 and m["completed_per_episode"][-1])
    return {"tasks": len(ran), "clean": clean, "share": round(clean / len(ran), 4) if ran else None}


def run_tasks(out_dir: str | Path, tasks: list[Task], stream=sys.stdout, **demo_options) -> dict:
    """Run every task of ``tasks`` with memory off and hint (``demo_options`` as for ``run_demo``, no
    ``memory`` or ``task``); writes ``results.jsonl``, ``summary.json`` and ``report.md``."""
    from nudgebot.experiments.compare_memory import run_compare_memory

    if not tasks:
        raise NudgebotError("tasks: expected at least one task")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    results = out / "results.jsonl"
    results.unlink(missing_ok=True)
    rows: list[dict] = []
    try:
        for k, task in enumerate(tasks):
            folder = out / f"{k:02d}-{slug(task.name)}"
            folder.mkdir(parents=True, exist_ok=True)
            (folder / "task.json").write_text(json.dumps(task.to_mapping(), indent=2))
            stream.write(f"nudgebot tasks: {k + 1}/{len(tasks)} {task.name} ({len(task.steps)} steps) → {folder}\n")
            stream.flush()
            comparison = run_compare_memory(folder, task=task, stream=_Quiet(stream), **demo_options)
            row = {**task_row(task, comparison), "folder": folder.name}
            rows.append(row)
            with results.open("a", encoding="utf-8") as handle:
                handle.write(json.dumps(row) + "\n")
            stream.write("  " + row_line(row) + "\n")
            stream.flush()
    finally:
        summary = {"rows": rows, "clean_last_episode": {mode: clean_last_episode(rows, mode) for mode in COMPARED_MODES}}
        (out / "summary.json").write_text(json.dumps(summary, indent=2))
        (out / "report.md").write_text("\n".join(report_lines(summary)) + "\n")
    return summary


class _Quiet:
    """A stream that keeps only the episode result lines of a demo (one per episode)."""

    def __init__(self, stream) -> None:
        self.stream = stream

    def write(self, text: str) -> None:
        if text.startswith("episode ") and ":" in text:
            self.stream.write("    " + text)

    def flush(self) -> None:
        self.stream.flush()


def row_line(row: dict) -> str:
    """One task's figures on a line."""
    parts = []
    for mode, m in row["modes"].items():
        parts.append(f"memory {mode}: corrections {m['corrections_per_episode']}, right unaided "
                     f"{[share(v) for v in m['unaided_share_per_episode']]}, right at first proposal "
                     f"{[share(v) for v in m['first_proposal_share_per_episode']]}")
    return f"{row['task']}: " + "; ".join(parts)


def report_lines(summary: dict) -> list[str]:
    """The table as markdown lines."""
    lines = ["# nudgebot tasks: two episodes per task, memory off beside memory hint", "",
             "Corrections per episode [episode 1, episode 2]; *right unaided*: the share of steps whose first "
             "proposal was the wanted action, from the model, without a hint; *right at first proposal*: hint "
             "or not. A task whose episode did not complete shows its steps done.", "",
             "| task | steps | " + " | ".join(f"{m}: corrections | {m}: right unaided | {m}: right at first proposal"
                                            for m in COMPARED_MODES) + " |",
             "|---|---|" + "---|---|---|" * len(COMPARED_MODES)]
    for row in summary["rows"]:
        cells = []
        for mode in COMPARED_MODES:
            m = row["modes"].get(mode)
            if m is None:
                cells += ["—"] * 3
                continue
            done = "" if all(m["completed_per_episode"]) else \
                f" (steps done {m['steps_done_per_episode']})"
            cells += [f"{m['corrections_per_episode']}{done}",
                      ", ".join(share(v) for v in m["unaided_share_per_episode"]),
                      ", ".join(share(v) for v in m["first_proposal_share_per_episode"])]
        lines.append(f"| [{row['task']}]({row['folder']}/report.md) | {row['steps']} | " + " | ".join(cells) + " |")
    lines += ["", "The person's effort per episode (pushes, impulse N·s, time in contact s; with asking on, "
              "questions asked / answered by a nudge / timed out):", ""]
    for row in summary["rows"]:
        for mode in COMPARED_MODES:
            m = row["modes"].get(mode)
            if m is None or not m.get("effort_per_episode"):
                continue
            effort = "; ".join(f"{e['pushes']}, {e['impulse_ns']:.2f}, {e['contact_s']:.2f}"
                               for e in m["effort_per_episode"])
            asks = "; ".join(f"{a['asks']}/{a['answered']}/{a['timed_out']}" for a in m.get("asking_per_episode", [])
                             if a.get("asks"))
            lines.append(f"- {row['task']}, memory {mode}: {effort}" + (f"; asks {asks}" if asks else ""))
    lines.append("")
    for mode, c in summary["clean_last_episode"].items():
        if c["tasks"]:
            lines.append(f"- memory {mode}: {c['clean']} of {c['tasks']} tasks ({share(c['share'])}) completed "
                         "episode 2 with no correction.")
    return lines + [""]
