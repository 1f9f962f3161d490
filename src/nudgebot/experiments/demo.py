"""`nudgebot demo`: a task (by default the cooking task) end to end, episode after episode, learning
from corrections.

Each episode is a fresh kitchen and a fresh session; the planner — its chat
history and correction memory, and the loaded model — carries over, so episode
2 is the same task with what episode 1 taught. Every interaction goes to
``DIR/history.jsonl`` before the robot acts on it. Beside the corrections, each episode records what
the planner proposed by itself for every step (:mod:`nudgebot.experiments.proposals`).
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

from nudgebot.errors import NudgebotError
from nudgebot.experiments.proposals import ProposalLog, StepProposal, proposal_figures
from nudgebot.planner.conformal import AskConfig
from nudgebot.planner.history import History
from nudgebot.planner.planner import Planner
from nudgebot.session.events import EventLog
from nudgebot.session.progress import ProgressLine
from nudgebot.session.summary import summarize
from nudgebot.sim.co_carry_person import CoCarryPerson
from nudgebot.sim.task_person import COOKING_TASK, TaskPerson, task_scenario
from nudgebot.task.scene import Scene
from nudgebot.task.task_file import Task
from nudgebot.task.task_reach import check_task_reach

# An episode whose planner fails this many times in a row ends (the robot holds meanwhile).
MAX_PLANNER_FAILURES = 3


@dataclass
class Episode:
    number: int
    summary: dict = field(default_factory=dict)
    completed: bool = False
    steps_done: int = 0
    ended_because: str = ""
    planner_failed: bool = False      # ended by MAX_PLANNER_FAILURES: later episodes would fail the same way
    wall_time_s: float = 0.0
    trace_path: str = ""
    proposals: tuple[StepProposal, ...] = ()   # the planner's first proposal per step
    asking: dict = field(default_factory=lambda: {"asks": 0, "answered": 0, "timed_out": 0, "candidates": []})
    corrected_steps: tuple[int, ...] = ()      # the step (index) each correction was made at


class LiveView:
    """A readable line per event on the terminal (or any stream), plus a progress line."""

    def __init__(self, episode: int, stream=sys.stdout) -> None:
        self.episode = episode
        self.stream = stream
        self.progress = ProgressLine()

    def __call__(self, event: dict) -> None:
        kind, t = event["type"], event["t"]
        text = {
            "planner_reply": lambda e: f"LLM → {e.get('action')}   ({e.get('source')}, {e.get('latency_s', 0):.2f} s)",
            "reply_rejected": lambda e: f"reply rejected: {e.get('reason')}",
            "planner_error": lambda e: (f"{e.get('error')}; the robot holds" if e.get("finished")
                                        else f"planner failed: {e.get('error')}; the robot holds"),
            "action_completed": lambda e: f"done: {e.get('action')}",
            "push_started": lambda e: f"the person pushes toward '{e.get('to')}'",
            "correction_detected": lambda e: f"CORRECTION: {e.get('from')} → {e.get('to')}",
            "object_attached": lambda e: f"holding '{e.get('object')}'",
            "object_released": lambda e: f"put '{e.get('object')}' {e.get('at')}",
            "human_intent": lambda e: f"the person reaches for '{e.get('approaching')}'" if e.get("approaching") else None,
            "asking": lambda e: f"ASKING: {' or '.join(e.get('candidates', []))}? (nudge to choose; "
                                f"{e.get('top')} in {e.get('wait_s')} s)",
            "asking_answered": lambda e: f"the person chose {e.get('action')}",
            "asking_timed_out": lambda e: f"no nudge: {e.get('action')}",
        }.get(kind)
        line = text(event) if text else None
        if line:
            if self.progress.enabled:
                self.stream.write("\r\033[K")
            self.stream.write(f"  [episode {self.episode} {t:6.1f} s] {line}\n")
            self.stream.flush()


def wanted_goal(person: TaskPerson):
    """In co-carry the task's person walks the item to the attractor of the step they want next."""
    def goal(action, aim_of):
        wanted = person.wanted
        ds = None if wanted is None or person.attractor_of is None else person.attractor_of(wanted)
        return None if ds is None else (ds.position, ds.orientation)
    return goal


def run_demo(out_dir: str | Path, episodes: int = 2, backend_name: str = "local", memory: str = "hint",
             steps: int | None = None, seed: int = 0, episode_time_s: float = 600.0, backend_options=None,
             stream=sys.stdout, plots: bool = True, task: Task = COOKING_TASK, record: str | Path | None = None,
             ask: AskConfig | None = None) -> dict:
    """Run ``task``'s first ``steps`` steps (None: all) ``episodes`` times; writes history, events,
    summary.json and report.md into ``out_dir``. A step the simulated arm cannot reach is refused first.
    ``record``: also a Rerun recording (``.rrd``) of every episode, one after the other. ``ask``: asking by
    waiting when the planner is unsure (nudgebot.session.asking); None: off."""
    from nudgebot.planner.backends import create
    from nudgebot.session.session import SessionConfig
    from nudgebot.sim.build import build_session

    if episodes < 1:
        raise NudgebotError(f"--episodes expected >= 1, got {episodes}")
    if not episode_time_s > 0:
        raise NudgebotError(f"--episode-time expected > 0 s, got {episode_time_s}")
    if not isinstance(task, Task):
        raise NudgebotError(f"--task: expected a Task, got {type(task).__name__}")
    if steps is not None:
        if isinstance(steps, bool) or not isinstance(steps, int) or not 1 <= steps <= len(task.steps):
            raise NudgebotError(f"--steps expected 1–{len(task.steps)}, got {steps}")
        task = task.first(steps)
    check_task_reach(task, where=f"task {task.name!r}")
    recording = None
    if record is not None:   # before the model loads: a missing extra is one line
        from nudgebot.record.arm_model import iiwa_model
        from nudgebot.record.rerun_log import Recording

        recording = Recording(record, iiwa_model())
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for stale in ("history.jsonl", "report.md", "summary.json"):
        (out / stale).unlink(missing_ok=True)
    scenario = task_scenario(task, episode_time_s, seed, memory)
    stream.write(f"nudgebot demo: {task.name}, {len(task.steps)} steps × {episodes} episode(s), "
                 f"backend {backend_name}, memory {memory}\n")
    if backend_name == "local":
        stream.write("  loading the embedded model (the first prompt takes a few seconds) …\n")
    stream.flush()
    backend = create(backend_name, **(backend_options or {}))
    history = History(out / "history.jsonl")
    planner = Planner(backend, history=history, memory_mode=memory, scene=scenario.scene)
    # no planner prefetch: the demo's sim runs faster than real time, so an action leaves the model
    # too little time to prepare the next prompt, and its threads slow the loop (docs/performance.md)
    config = SessionConfig(first_query_s=1.5, prefetch_planner=False, ask=ask)
    results: list[Episode] = []
    interrupted = False
    try:
        for number in range(1, episodes + 1):
            episode = Episode(number)
            results.append(episode)
            try:
                interrupted = _run_episode(episode, scenario, planner, task.steps, out, config, seed, stream,
                                           build_session, recording)
            except KeyboardInterrupt:   # while the episode's session was being built
                episode.ended_because, interrupted = "interrupted (Ctrl-C)", True
            if interrupted:
                break
            if episode.planner_failed and number < episodes:
                stream.write(f"nudgebot demo: stopping after episode {number}: {episode.ended_because}\n")
                break
    finally:
        backend.close()
        history.close()
        if recording is not None:
            recording.close()
        summary = _summary(results, task, backend_name, memory, interrupted)
        (out / "summary.json").write_text(json.dumps(summary, indent=2))
        from nudgebot.experiments.report import write_report

        write_report(out, summary, results, task.steps, plots=plots)
    if interrupted:
        raise KeyboardInterrupt
    return summary


def _run_episode(episode, scenario, planner, task, out, config, seed, stream, build_session, recording=None) -> bool:
    """Run one episode; True if it was interrupted (Ctrl-C)."""
    from nudgebot.record.rerun_log import Sampler

    events_path = out / f"episode_{episode.number}_events.jsonl"
    events_path.unlink(missing_ok=True)
    events = EventLog(events_path)
    person = TaskPerson(task)
    carrier = CoCarryPerson(person, {o.name: o.mass_kg for o in scenario.scene.objects}, goal=wanted_goal(person),
                            holding=scenario.scene.co_carried)
    session = build_session(replace(scenario, name=f"{scenario.name} episode {episode.number}"), events,
                            config=config, seed=seed, planner=planner, human=carrier)
    person.attractor_of = session.attractor
    proposals = ProposalLog(task, lambda: person.progress)
    events.listeners.append(proposals)
    view = LiveView(episode.number, stream)
    events.listeners.append(view)
    failures = {"n": 0}

    def watch(event: dict) -> None:
        if event["type"] == "planner_error":
            failures["n"] += 1
            failures["error"] = event.get("error")
            if failures["n"] >= MAX_PLANNER_FAILURES:
                episode.ended_because = f"the planner failed {failures['n']} times in a row: {event.get('error')}"
                episode.planner_failed = True
                session.stop_requested = True
        elif event["type"] == "planner_reply":
            failures["n"] = 0
        elif event["type"] == "action_completed" and person.done:
            session.stop_requested = True
        elif event["type"] == "asking":
            episode.asking["asks"] += 1
            episode.asking["candidates"].append(len(event.get("candidates", [])))
        elif event["type"] in ("asking_answered", "asking_timed_out"):
            episode.asking["answered" if event["type"] == "asking_answered" else "timed_out"] += 1

    events.listeners.append(watch)
    progress, every_s = view.progress, 0.5
    if recording is not None:   # the state ~20 times a sim second, the progress line as before
        events.listeners.append(recording.begin_session())
        offset_s = recording.offset_s
        progress, every_s = Sampler(recording, view.progress), 0.05
    stream.write(f"episode {episode.number}\n")
    start = time.perf_counter()
    interrupted = False
    try:
        session.run(scenario.run.duration_s, until_idle=True, progress=progress, progress_every_s=every_s)
        if session.idle and not person.done and not episode.ended_because:
            episode.ended_because = f"the planner gave up: {failures.get('error')}"
    except KeyboardInterrupt:
        interrupted = True
        episode.ended_because = "interrupted (Ctrl-C)"
    finally:
        view.progress.done()
        episode.wall_time_s = time.perf_counter() - start
        episode.summary = summarize(session)
        episode.summary["wall_time_s"] = round(episode.wall_time_s, 3)
        if carrier.effort()["carried_s"] > 0.0:  # what the person felt carrying a heavy item with the robot
            episode.summary["co_carry_effort"] = carrier.effort()
        episode.steps_done = person.progress
        episode.proposals = proposals.proposals
        episode.corrected_steps = tuple(proposals.corrected_steps)
        episode.completed = person.done
        if not episode.ended_because:
            episode.ended_because = "task completed" if person.done else f"time limit ({scenario.run.duration_s:.0f} s)"
        trace_path = out / f"episode_{episode.number}_trace.json"
        session.trace.save(trace_path)
        episode.trace_path = str(trace_path)
        session.close()
        events.close()
        if recording is not None:
            recording.add_trace(session.trace, offset_s)
    figures = proposal_figures(episode.proposals)
    stream.write(f"episode {episode.number}: {episode.ended_because}; {person.progress}/{len(task)} steps, "
                 f"{len(episode.summary['corrections'])} correction(s), right unaided "
                 f"{figures['unaided_share']:.0%}, right at first proposal {figures['first_proposal_share']:.0%}, "
                 f"{episode.wall_time_s:.1f} s wall\n")
    return interrupted


def _summary(results: list[Episode], task: Task, backend_name: str, memory: str, interrupted: bool) -> dict:
    episodes = []
    for ep in results:
        s = ep.summary
        pushes = s.get("pushes", [])
        proposals = ep.proposals or tuple(StepProposal(i, step.wanted.text) for i, step in enumerate(task.steps))
        episodes.append({
            "episode": ep.number,
            "completed": ep.completed,
            "steps_done": ep.steps_done,
            "ended_because": ep.ended_because,
            "corrections": s.get("corrections", []),
            "actions": s.get("actions", []),
            "rejected_replies": s.get("rejected_replies", 0),
            "human_effort": {"pushes": len(pushes),
                             "peak_force_n": max((p["peak_force_n"] for p in pushes), default=0.0),
                             "impulse_ns": round(sum(p["impulse_ns"] for p in pushes), 3),
                             # the person's hand on the arm: each push from its start to its end (or the run's)
                             "contact_s": round(sum((p["t_end"] if p["t_end"] is not None else s.get("sim_time_s", 0.0))
                                                    - p["t_start"] for p in pushes), 3),
                             **({"co_carry": s["co_carry_effort"]} if "co_carry_effort" in s else {})},
            "time_to_complete_s": s.get("sim_time_s") if ep.completed else None,
            "sim_time_s": s.get("sim_time_s"),
            "wall_time_s": round(ep.wall_time_s, 3),
            "ends_as_planned": _ends_as_planned(s, task.states[-1]),
            "corrected_steps": list(ep.corrected_steps),
            "asking": ep.asking,
            **proposal_figures(proposals),
        })
    # a correction belongs to the step the person wanted then (a task may want one action twice)
    first = set(episodes[0]["corrected_steps"]) if episodes else set()
    repeated = [[f"step {i + 1}: {task.steps[i].wanted.text}" for i in sorted(first & set(e["corrected_steps"]))]
                for e in episodes[1:]]
    return {"task_name": task.name, "task": [step.wanted.text for step in task.steps], "backend": backend_name,
            "memory": memory, "episodes": episodes,
            "corrections_per_episode": [len(e["corrections"]) for e in episodes],
            "steps_done_per_episode": [e["steps_done"] for e in episodes],
            "unaided_share_per_episode": [e["unaided_share"] for e in episodes],
            "first_proposal_share_per_episode": [e["first_proposal_share"] for e in episodes],
            "human_effort_per_episode": [e["human_effort"] for e in episodes],
            "asking_per_episode": [{k: e["asking"][k] for k in ("asks", "answered", "timed_out")} for e in episodes],
            "repeated_corrections": repeated, "interrupted": interrupted,
            "wall_time_s": round(sum(e["wall_time_s"] for e in episodes), 3)}


def _ends_as_planned(summary: dict, planned: Scene, tolerance_m: float = 1e-3) -> bool:
    """Whether the episode left every object where the task's steps put it and the robot holding what
    they leave it holding (``planned``: the scene after the last step; a held object moves with the hand)."""
    positions = summary.get("object_positions", {})
    if summary.get("holdings", {}).get("robot") != planned.robot_holding:
        return False
    return all(name in positions and sum((a - b) ** 2 for a, b in zip(positions[name], planned[name].position))
               <= tolerance_m ** 2 for name in (o.name for o in planned.objects) if name != planned.robot_holding)
