"""A scenario run headless, in the simulated kitchen or on a real arm: events.jsonl, history.jsonl, summary.json, trace.json
and, on request, figures in one folder."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import TextIO

from nudgebot.errors import NudgebotError
from nudgebot.planner.history import History
from nudgebot.real.build import build_real_session, check_objects_reachable
from nudgebot.real.run import parse_robot, run_on_arm
from nudgebot.record.rerun_log import Sampler
from nudgebot.scenario import Scenario
from nudgebot.session.build import scenario_planner
from nudgebot.session.events import EventLog
from nudgebot.session.progress import ProgressLine
from nudgebot.session.summary import summarize
from nudgebot.sim.build import build_session


class PlannerProblems:
    """An event listener keeping the latest reason the planner gave no action: a failed decision's
    error (one that did not merely find the script used up, when there is one) or a rejected reply's."""

    def __init__(self) -> None:
        self.last: str | None = None
        self._finished: str | None = None

    def __call__(self, event: dict) -> None:
        if event["type"] == "planner_error":
            if event.get("finished"):
                self._finished = str(event.get("error"))
            else:
                self.last = str(event.get("error"))
        elif event["type"] == "reply_rejected":
            self.last = f"reply {str(event.get('reply'))[:80]!r} rejected: {event.get('reason')}"
        if self.last is None:
            self.last = self._finished


def _recording(path: str | Path | None, kind: str):
    if path is None:
        return None
    if kind != "sim":
        raise NudgebotError("--record: recordings are of the simulated arm for now (the cost of logging on a "
                            "real arm's 1 kHz control thread has not been measured)")
    from nudgebot.record.arm_model import iiwa_model
    from nudgebot.record.rerun_log import Recording

    return Recording(path, iiwa_model())


def run_scenario(scenario: Scenario, out_dir: str | Path, seed: int | None = None, plots: bool = False,
                 duration_s: float | None = None, backend_name: str | None = None,
                 memory_mode: str | None = None, progress: bool = True, robot: str = "sim",
                 notice: TextIO = sys.stderr, calibration: str | Path | None = None,
                 record: str | Path | None = None) -> dict:
    """Run a scenario headless in the simulated kitchen (``robot="sim"``) or on a real arm
    (``"franka:HOST"``); writes events.jsonl, history.jsonl, summary.json, trace.json (and figures)
    into ``out_dir``. On a real arm the summary also holds the control timing and why the run ended;
    an error that ended it is raised once everything is written. ``calibration``: a real arm's friction
    file (``nudgebot calibrate``). ``record``: also a Rerun recording (``.rrd``) of the run."""
    kind, host = parse_robot(robot)
    recording = _recording(record, kind)   # before an arm is touched: a missing extra is one line
    if calibration is not None and kind != "franka":
        raise NudgebotError("--calibration applies to a real arm (--robot franka:HOST); the simulated iiwa's "
                            "friction is its model's")
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise NudgebotError(f"--out {out}: cannot create the folder: {error.strerror}") from None
    events_path = out / "events.jsonl"
    events_path.unlink(missing_ok=True)
    arm = hand = None
    if kind == "franka":
        from nudgebot.real.calibration import franka_config
        from nudgebot.real.hand_world import HandWorld
        from nudgebot.robot.franka.arm import FrankaRobot
        from nudgebot.robot.franka.hand_process import HandProcess
        from nudgebot.robot.franka.reach import fr3_reachable, why_fr3_unreachable

        check_objects_reachable(scenario, why_fr3_unreachable, "FR3")
        config, uncalibrated = franka_config(calibration)
        arm = FrankaRobot(host, config)
        arm.connect()  # a refused connection or a wrong host: one line, before any file is written
        if uncalibrated:
            notice.write(f"nudgebot: {uncalibrated}\n")
        if scenario.gripper:  # its own process, started before torque control: the arm never waits for it
            try:
                hand = HandProcess(host)
                hand.start()
            except BaseException:
                arm.disconnect()
                raise
        if scenario.pushes or scenario.hand:
            notice.write("nudgebot: the scenario's [[human.*]] sections are ignored on a real arm "
                         "(its person is real)\n")
    events = EventLog(events_path)
    problems = PlannerProblems()
    events.listeners.append(problems)
    if recording is not None:
        events.listeners.append(recording.begin_session())
    history = History(out / "history.jsonl")
    ended, error = "", None
    try:
        if arm is None:
            session = build_session(scenario, events, seed=seed, backend_name=backend_name, memory_mode=memory_mode,
                                    history=history)
        else:
            planner = scenario_planner(scenario, backend_name, memory_mode, history, model_in_child=True)
            world = None if hand is None else HandWorld(scenario.scene, hand)
            session = build_real_session(scenario, arm, events, planner, reachable=fr3_reachable, seed=seed,
                                         world=world)
    except BaseException:
        if arm is not None:
            arm.disconnect()
        if hand is not None:
            hand.close()
        events.close()
        history.close()
        raise
    line = ProgressLine() if progress else None
    if recording is not None:   # the state sampled ~20 times a sim second, the terminal line as before
        line = Sampler(recording, line)
    try:
        if arm is None:
            session.run(duration_s, until_idle=True, progress=line, progress_every_s=0.05 if recording else 0.5)
        else:
            ended, error = run_on_arm(session, duration_s, progress=line)
    finally:
        if line is not None:
            line.done()
        summary = summarize(session)
        summary["planner_problem"] = problems.last
        session.close()
        if hand is not None:
            hand.close()  # after the commands queued have run
            summary["hand"] = list(hand.results)
        if arm is not None:
            summary["robot"] = robot
            summary["ended_because"] = ended
            summary["control"] = arm.timing._asdict()
        events.close()
        history.close()
        if recording is not None:
            recording.add_trace(session.trace)
            recording.close()
        (out / "summary.json").write_text(json.dumps(summary, indent=2))
        session.trace.save(out / "trace.json")
    if plots:
        from nudgebot.session.plots import plot_session

        summary["figures"] = [str(p) for p in plot_session(session.trace, summary, out)]
        (out / "summary.json").write_text(json.dumps(summary, indent=2))
    if error is not None:
        raise error
    return summary
