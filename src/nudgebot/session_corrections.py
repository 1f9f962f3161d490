"""The session's side of correction detection: step the watch, and act on its verdict (docs/design.md).

A bump, or an interaction mapped back to the executing action, returns the belief to that action's own
DS; one mapped to another action is a correction: recorded, told to the planner, and executed — the arm
converging to the corrected action's own attractor, the one its completion is checked against.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from nudgebot.correction import Outcome, correction_record

if TYPE_CHECKING:
    from nudgebot.session import Session


def watch_correction(session: "Session", t: float, dt: float, c: float, tracking_error: float) -> None:
    """Called every ``dt`` s while an action runs: step the watch with confidence ``c`` and the windowed
    tracking error (m/s, the contact fallback of an arm without a force estimate), and act on its verdict."""
    run = session._running
    contact = session.watch.in_contact(session.robot.external_wrench_estimate(), tracking_error)
    outcome, inter = session.watch.update(t, dt, c, contact)
    if outcome is Outcome.STARTED:
        session.events.emit("correction_started", t, action=run.executing, confidence=round(c, 3),
                             contact=contact)
        return
    if outcome is Outcome.NONE:
        return
    target = run.executing if outcome is Outcome.BUMP else session._dictionary.correction_target(
        session._estimate.position, session._estimate.orientation, run.executing)
    if target == run.executing:
        session.events.emit("correction_dismissed", t, action=run.executing, pushed_s=round(inter.pushed_s, 3))
        # a bump, or a push that ended where the action was going: its own attractor, which completion checks
        session.belief.reset_to(run.ds)
        session._estimate = run.ds
        return
    push = session.human.records[-1] if session.human.records else None
    correction = correction_record(t, inter, push, run.executing.text, target.text)
    session.corrections.append(correction)
    session.events.emit("correction_detected", t, **correction)
    session.planner.record_correction(run.state, run.executing, target)
    run.corrected_from, run.executing = run.planned, target
    run.ds = session._dictionary.to_ds(target)
    session.belief.reset_to(run.ds)  # the arm converges to the corrected action's own attractor
    session._estimate = run.ds
    # the corrected action starts like a planner action: confident (c is already ≥ correction_high,
    # so gains barely change), with no soft start since the robot is already moving
    session.monitor.reset(1.0)
    session._prefetch_next()  # the next prompt now reports the correction
