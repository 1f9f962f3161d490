"""`nudgebot demo --compare-memory`: the same task with memory off (the paper: corrections reach the
model only through its history) and with the memory hint (ours), side by side.

Each mode is a whole :func:`~nudgebot.experiments.demo.run_demo` into ``OUT/memory-<mode>``, with its
own backend, planner and history, the same seed and the same number of episodes; ``OUT/summary.json``
and ``OUT/report.md`` put the two next to each other: corrections per episode, steps done, the shares
of steps the planner got right unaided and at first proposal, and the wanted action's rank per step.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from nudgebot.experiments.report import share
from nudgebot.sim.task_person import COOKING_TASK
from nudgebot.task.task_file import Task

COMPARED_MODES = ("off", "hint")


def run_compare_memory(out_dir: str | Path, task: Task = COOKING_TASK, stream=sys.stdout, **demo_options) -> dict:
    """Run ``task`` once per mode of :data:`COMPARED_MODES`; ``demo_options`` as for ``run_demo`` (no
    ``memory``). Writes ``out_dir/summary.json`` and ``out_dir/report.md``; returns the summary."""
    from nudgebot.experiments.demo import run_demo

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for stale in ("report.md", "summary.json"):
        (out / stale).unlink(missing_ok=True)
    runs: dict[str, dict] = {}
    try:
        for mode in COMPARED_MODES:
            stream.write(f"nudgebot demo --compare-memory: memory {mode} → {out / f'memory-{mode}'}\n")
            stream.flush()
            runs[mode] = run_demo(out / f"memory-{mode}", memory=mode, stream=stream, task=task, **demo_options)
    finally:
        if runs:
            summary = comparison(task, runs)
            (out / "summary.json").write_text(json.dumps(summary, indent=2))
            (out / "report.md").write_text("\n".join(comparison_report(summary)) + "\n")
    return comparison(task, runs)


def comparison(task: Task, runs: dict[str, dict]) -> dict:
    """One row per memory mode run, from each run's summary."""
    rows = []
    for mode, s in runs.items():
        rows.append({"memory": mode, "folder": f"memory-{mode}",
                     "corrections_per_episode": s["corrections_per_episode"],
                     "steps_done_per_episode": s["steps_done_per_episode"],
                     "completed_per_episode": [e["completed"] for e in s["episodes"]],
                     "unaided_share_per_episode": s["unaided_share_per_episode"],
                     "first_proposal_share_per_episode": s["first_proposal_share_per_episode"],
                     "ranks_per_episode": [e["ranks"] for e in s["episodes"]],
                     "human_effort_per_episode": s.get("human_effort_per_episode", []),
                     "asking_per_episode": s.get("asking_per_episode", []),
                     "interrupted": s["interrupted"], "wall_time_s": s["wall_time_s"]})
    first = next(iter(runs.values()), {})
    # the steps as run (``--steps`` may cut the task)
    steps = first.get("task", [step.wanted.text for step in task.steps])
    return {"task_name": task.name, "task": steps, "backend": first.get("backend"), "rows": rows}


def comparison_report(summary: dict) -> list[str]:
    """The comparison as markdown lines."""
    steps = len(summary["task"])
    lines = [f"# nudgebot demo --compare-memory: {summary['task_name']}", "",
             f"Backend `{summary['backend']}`. The person wants: {', '.join(summary['task'])}.", "",
             "Memory `off` is the paper's setting: a correction reaches the model only through the chat "
             "history. `hint` adds a sentence naming the remembered correction to the prompt of the same "
             "situation. Each ran with its own planner and history, the same seed and episodes. *Right "
             "unaided*: the share of steps whose first proposal was the wanted action, from the model, "
             "without a hint in the prompt; *right at first proposal*: hint or not.", "",
             "| memory | corrections per episode | steps done | right unaided | right at first proposal | "
             "wall time (s) | report |", "|---|---|---|---|---|---|---|"]
    for row in summary["rows"]:
        done = ", ".join(f"{n}/{steps}" for n in row["steps_done_per_episode"])
        lines.append(f"| {row['memory']} | {row['corrections_per_episode']} | {done} | "
                     f"{', '.join(share(v) for v in row['unaided_share_per_episode'])} | "
                     f"{', '.join(share(v) for v in row['first_proposal_share_per_episode'])} | "
                     f"{row['wall_time_s']:.1f} | [{row['folder']}/report.md]({row['folder']}/report.md) |")
        if row["interrupted"]:
            lines.append(f"| | *memory {row['memory']} was interrupted: partial* | | | | | |")
    lines += ["", "Rank of the wanted action among the valid replies by the backend's scores, per step and "
              "episode (1 = best; — without scores or when the step was not reached):", "",
              "| step | wanted | " + " | ".join(f"memory {r['memory']}" for r in summary["rows"]) + " |",
              "|---|---|" + "---|" * len(summary["rows"])]
    for i, wanted in enumerate(summary["task"]):
        cells = [", ".join("—" if ranks[i] is None else str(ranks[i]) for ranks in row["ranks_per_episode"])
                 for row in summary["rows"]]
        lines.append(f"| {i + 1} | {wanted} | " + " | ".join(cells) + " |")
    return lines + [""]
