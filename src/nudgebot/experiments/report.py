"""The demo's report: transcript, per-episode figures, what the planner proposed by itself per step,
Fig. 3 e–g per correction, learning curve."""

from __future__ import annotations

from pathlib import Path

from nudgebot.session.events import read_events
from nudgebot.session.trace import Trace


def _learning_curve(summary: dict, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    counts = summary["corrections_per_episode"]
    fig, ax = plt.subplots(figsize=(5, 3.2), constrained_layout=True)
    episodes = list(range(1, len(counts) + 1))
    ax.bar(episodes, counts, color="tab:red", alpha=0.8)
    for x, y in zip(episodes, counts):
        ax.text(x, y + 0.05, str(y), ha="center", va="bottom")
    ax.set_xticks(episodes)
    ax.set_xlabel("episode")
    ax.set_ylabel("corrections")
    ax.set_ylim(0, max(counts + [1]) * 1.3)
    ax.set_title(f"corrections per episode (memory: {summary['memory']})")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _transcript(events_path: Path) -> list[str]:
    lines = []
    for event in read_events(events_path):
        kind = event["type"]
        if kind == "planner_reply":
            prompt = event.get("prompt", "").replace("\n", " ")
            lines += [f"- **{event['t']:.1f} s — prompt:** {prompt}",
                      f"  - **reply** ({event.get('source')}, {event.get('latency_s', 0):.2f} s): "
                      f"`{event.get('reply', '').strip()[:300]}` → **{event.get('action')}**"]
        elif kind == "reply_rejected":
            lines.append(f"  - rejected reply `{event.get('reply', '')[:120]}`: {event.get('reason')}")
        elif kind == "planner_error":
            lines.append(f"  - **planner error:** {event.get('error')} (the robot holds)")
        elif kind == "push_started":
            lines.append(f"  - {event['t']:.1f} s: the person pushes toward '{event.get('to')}'")
        elif kind == "correction_detected":
            lines.append(f"  - **{event['t']:.1f} s: correction {event.get('from')} → {event.get('to')}** "
                         f"(peak {event.get('peak_force_n')} N, impulse {event.get('impulse_ns')} N·s)")
        elif kind == "action_completed":
            lines.append(f"  - {event['t']:.1f} s: completed {event.get('action')}")
        elif kind == "action_failed":
            why = f" ({event['reason']})" if event.get("reason") else ""
            lines.append(f"  - {event['t']:.1f} s: failed {event.get('action')}{why}")
    return lines


def _asks(asking: dict | None) -> str:
    """An episode's questions to the person: how many, answered by a nudge, timed out."""
    if not asking:
        return "-"
    return f"{asking['asks']} ({asking['answered']}, {asking['timed_out']})"


def write_report(out: Path, summary: dict, episodes, task, plots: bool = True) -> Path:
    """Write ``out/report.md`` (and its figures); safe to call on a partial run."""
    lines = [f"# nudgebot demo: {summary.get('task_name', 'cooking beans')}", "",
             f"Backend `{summary['backend']}`, memory `{summary['memory']}`. "
             f"The person wants: {', '.join(step.wanted.text for step in task)}.", ""]
    if summary.get("interrupted"):
        lines += ["**The run was interrupted; this report is partial.**", ""]
    lines += ["| episode | completed | steps | corrections | right unaided | right at first proposal | pushes | "
              "peak force (N) | impulse (N·s) | contact (s) | asks (answered, timed out) | sim time (s) | wall time (s) |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for e in summary["episodes"]:
        effort = e["human_effort"]
        lines.append(f"| {e['episode']} | {'yes' if e['completed'] else 'no — ' + e['ended_because']} | "
                     f"{e['steps_done']}/{len(task)} | {len(e['corrections'])} | {share(e.get('unaided_share'))} | "
                     f"{share(e.get('first_proposal_share'))} | {effort['pushes']} | "
                     f"{effort['peak_force_n']:.1f} | {effort['impulse_ns']:.2f} | {effort.get('contact_s', 0.0):.2f} | "
                     f"{_asks(e.get('asking'))} | {_seconds(e['sim_time_s'])} | "
                     f"{e['wall_time_s']:.1f} |")
    lines.append("")
    for e in summary["episodes"]:  # a heavy item carried together: what the person lifted (nudgebot.sim.co_carry_person)
        carried = e["human_effort"].get("co_carry")
        if carried:
            lines.append(f"Episode {e['episode']}: the person carried with the robot for {carried['carried_s']:.1f} s, "
                         f"lifting {carried['mean_lift_n']:.1f} N on average (whole force: mean "
                         f"{carried['mean_force_n']:.1f} N, peak {carried['peak_force_n']:.1f} N).")
    for i, repeated in enumerate(summary.get("repeated_corrections", []), start=2):
        lines.append(f"Episode {i} repeated {len(repeated)} of episode 1's corrections"
                     + (f": {', '.join(repeated)}." if repeated else "."))
    lines.append("")
    lines += proposal_table(summary["episodes"])
    if plots and summary["episodes"]:
        lines += [f"![learning curve]({_learning_curve(summary, out / 'learning_curve.png').name})", ""]
    for episode, e in zip(episodes, summary["episodes"]):
        lines += [f"## Episode {e['episode']}", ""]
        if plots and episode.trace_path and Path(episode.trace_path).exists():
            from nudgebot.session.plots import plot_window

            trace = Trace.load(episode.trace_path)
            if len(trace):
                figure = plot_window(trace, episode.summary, out / f"episode_{e['episode']}.png",
                                     title=f"episode {e['episode']}")
                lines += [f"![episode {e['episode']}]({figure.name})", ""]
                for j, c in enumerate(e["corrections"], start=1):
                    figure = plot_window(trace, episode.summary, out / f"episode_{e['episode']}_correction_{j}.png",
                                         max(0.0, c["t_push_start"] - 1.0), c["t_detected"] + 2.0,
                                         title=f"episode {e['episode']}, correction {j}: {c['from']} → {c['to']}")
                    lines += [f"![correction {j}]({figure.name})", ""]
        events_path = out / f"episode_{e['episode']}_events.jsonl"
        if events_path.exists():
            lines += ["### Transcript", ""] + _transcript(events_path) + [""]
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def proposal_table(episodes: list[dict]) -> list[str]:
    """Per step, each episode's first proposal, where it came from, whether the prompt had a memory hint,
    and the wanted action's rank among the valid replies by the backend's scores."""
    if not episodes or not episodes[0].get("proposals"):
        return []
    lines = ["### What the planner proposed by itself", "",
             "Its first proposal while the person wanted each step (before any correction of that step); "
             "*unaided*: the wanted action, from the model, with no memory hint in the prompt; rank: the "
             "wanted action's place among the valid replies by the backend's scores (1 = best; — when the "
             "backend gives none).", "",
             "| step | wanted | " + " | ".join(f"episode {e['episode']}: proposal (from, hint, rank)" for e in episodes)
             + " |", "|---|---|" + "---|" * len(episodes)]
    for i, first in enumerate(episodes[0]["proposals"]):
        cells = []
        for e in episodes:
            p = e["proposals"][i]
            if p["proposal"] is None:
                cells.append("not reached")
                continue
            mark = "✔ unaided" if p["unaided"] else ("✔" if p["right"] else "✘")
            rank = "—" if p["rank"] is None else f"{p['rank']}/{p['choices']}"
            cells.append(f"{mark} {p['proposal']} ({p['source']}, {'hint' if p['hinted'] else 'no hint'}, {rank})")
        lines.append(f"| {i + 1} | {first['wanted']} | " + " | ".join(cells) + " |")
    return lines + [""]


def share(value: float | None) -> str:
    """A share for a table: "67 %"; "—" when there is none."""
    return "—" if value is None else f"{value:.0%}"


def _seconds(value: float | None) -> str:
    """A time for the table; "—" for an episode interrupted before its session ran."""
    return "—" if value is None else f"{value:.1f}"
