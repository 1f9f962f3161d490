"""The session's side of correction detection: step the watch, and act on its verdict (docs/design.md).

A bump, or an interaction mapped back to the executing action, returns the belief to that action's own
DS (a bump the confidence too: the action goes on as if untouched); one mapped to another action is a correction: recorded, told to the planner, and executed — the arm
converging to the corrected action's own attractor, the one its completion is checked against.
"""

from __future__ import annotations

from nudgebot.session.correction import Outcome, correction_record


class CorrectionResponse:
    """Part of :class:`nudgebot.session.session.Session` (a mixin of its own methods, kept apart for size): it
    uses the session's running action, estimate, dictionary, belief, watch, planner and events."""

    def _watch_correction(self, t: float, dt: float, c: float, tracking_error: float) -> None:
        """Called every ``dt`` s while an action runs: step the watch with confidence ``c`` and the windowed
        tracking error (m/s, the contact fallback of an arm without a force estimate), and act on its verdict."""
        run = self._running
        contact = self.watch.in_contact(self.robot.external_wrench_estimate(), tracking_error)
        outcome, inter = self.watch.update(t, dt, c, contact)
        if outcome is Outcome.STARTED:
            self.events.emit("correction_started", t, action=run.executing, confidence=round(c, 3),
                             contact=contact)
            return
        if outcome is Outcome.NONE:
            return
        target = run.executing if outcome is Outcome.BUMP else self._dictionary.correction_target(
            self._estimate.position, self._estimate.orientation, run.executing)
        if target == run.executing:
            self.events.emit("correction_dismissed", t, action=run.executing, pushed_s=round(inter.pushed_s, 3))
            # a bump, or a push that ended where the action was going: its own attractor, which completion checks
            self.belief.reset_to(run.ds)
            self._estimate = run.ds
            if outcome is Outcome.BUMP:
                # nothing meant: the action goes on confident until the arm tracks it again. Left to climb
                # back at the ascent rate from where the bump put it (near 0), the gains stayed near zero for
                # seconds, the arm drifted where the bump sent it, and the stall watch failed the action
                # (docs/sweep.md)
                self.monitor.reset(1.0, settle=True)
            return
        push = self.human.records[-1] if self.human.records else None
        correction = correction_record(t, inter, push, run.executing.text, target.text)
        self.corrections.append(correction)
        self.events.emit("correction_detected", t, **correction)
        self.planner.record_correction(run.state, run.executing, target)
        run.corrected_from, run.executing = run.planned, target
        run.ds = self._dictionary.to_ds(target)
        self.belief.reset_to(run.ds)  # the arm converges to the corrected action's own attractor
        self._estimate = run.ds
        # the corrected action starts like a planner action: confident (c is already ≥ correction_high,
        # so gains barely change), with no soft start since the robot is already moving
        self.monitor.reset(1.0)
        self._prefetch_next()  # the next prompt now reports the correction
