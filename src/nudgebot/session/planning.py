"""Asking the planner without stopping the control loop.

A decision runs in a worker thread while the loop goes on (the arm holds, compliant); a backend that
answers at once (``Backend.immediate``: the scripted one) is asked inside the loop instead, in zero
sim time, so its runs do not depend on thread timing. While a generating model thinks, the simulated
loop runs no faster than the wall clock (``pace``), so a slow model costs the robot real waiting time,
as it would on hardware.
"""

from __future__ import annotations

import time
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import replace
from typing import Callable

import numpy as np

from nudgebot.ds import DSAction
from nudgebot.planner.planner import Decision, Planner
from nudgebot.session.events import EventLog
from nudgebot.session.inline_executor import InlineExecutor
from nudgebot.task.actions import SemanticAction
from nudgebot.task.scene import Scene
from nudgebot.task.state import PlannerState, expected_state


class PlannerLink:
    """One pending decision at a time; ``next_query_s`` is when to ask next (None: not until told)."""

    def __init__(self, planner: Planner, events: EventLog, first_query_s: float, replan_after_hold_s: float,
                 pace: bool) -> None:
        self.planner = planner
        self.events = events
        self.next_query_s: float | None = first_query_s
        self.rejected_replies = 0
        self._replan_after_hold_s = replan_after_hold_s
        self._pace = pace
        self._executor = (InlineExecutor() if getattr(planner.backend, "immediate", False)
                          else ThreadPoolExecutor(max_workers=1, thread_name_prefix="planner"))
        self._pending: Future | None = None
        self._pending_state: PlannerState | None = None
        self._pending_since_wall = 0.0
        self._pending_since_sim = 0.0
        self._expected: tuple | None = None  # ((scene, action, corrected), the state it ends in), for prefetches
        self.last_decision: Decision | None = None  # the decision poll last returned an action of (its scores)

    @property
    def thinking(self) -> bool:
        """A decision is pending."""
        return self._pending is not None

    @property
    def idle(self) -> bool:
        """Nothing pending and nothing scheduled: the planner has given up."""
        return self._pending is None and self.next_query_s is None

    @property
    def expected_next_state(self) -> PlannerState | None:
        """The state the running action is expected to end in, if it was prepared for a prefetch."""
        return None if self._expected is None else self._expected[1]

    def prefetch(self, scene: Scene, action: SemanticAction, corrected: bool, attractor: DSAction,
                 human_approaching: str | None, tolerance_m: float, tolerance_rad: float,
                 reachable: Callable[[np.ndarray, np.ndarray], bool] | None) -> None:
        """Let the planner prepare the decision expected once ``action`` (its DS ``attractor``) ends in
        ``scene``; completion tolerances in m and rad; ``reachable`` as the session's dictionary uses it."""
        if not self.planner.prefetches:
            return
        key, expected = self._expected if self._expected is not None else (None, None)
        if key != (scene, action, corrected):
            # a new action, correction or scene; the person's approach alone, which changes more often,
            # changes only that field (building the next state's dictionary takes milliseconds)
            expected = expected_state(scene, action, corrected, attractor, human_approaching, tolerance_m,
                                      tolerance_rad, reachable)
            self._expected = ((scene, action, corrected), expected)
        self.planner.prefetch(replace(expected, human_approaching=human_approaching))

    def poll(self, t: float, state: Callable[[], PlannerState], scene: Callable[[], Scene]
             ) -> tuple[SemanticAction, PlannerState] | None:
        """At sim time t (s): ask if a query is due (``state()`` and ``scene()`` describe the now), or
        collect the pending answer. Returns the chosen action and the state it was chosen in, once."""
        if self._pending is None:
            if self.next_query_s is None or t < self.next_query_s:
                return None
            self._pending_state = state()
            self.events.emit("planner_query", t, valid=len(self._pending_state.valid_actions))
            self.planner.set_scene(scene())
            self._pending = self._executor.submit(self.planner.decide, self._pending_state)
            self._pending_since_wall, self._pending_since_sim = time.perf_counter(), t
            self.next_query_s = None
        if not self._pending.done():
            if self._pace:  # hold no faster than the wall clock while the model thinks
                ahead = (t - self._pending_since_sim) - (time.perf_counter() - self._pending_since_wall)
                if ahead > 0.0:
                    time.sleep(min(ahead, 0.01))
            return None
        decision: Decision = self._pending.result()
        asked, self._pending = self._pending_state, None
        for reply, reason in decision.attempts:
            if reason != "ok":
                self.rejected_replies += 1
                self.events.emit("reply_rejected", t, reply=reply[:500], reason=reason)
        if decision.action is None:
            finished = "no replies left" in (decision.error or "")
            self.events.emit("planner_error", t, error=decision.error, finished=finished)
            self.events.emit("hold", t, reason=decision.error)
            self.next_query_s = None if finished else t + self._replan_after_hold_s
            return None
        self.events.emit("planner_reply", t, reply=decision.reply[:2000], action=decision.action,
                         source=decision.source, latency_s=round(decision.latency_s, 3), prompt=decision.prompt,
                         hinted=decision.hinted, scores=decision.scores)
        self.last_decision = decision
        return decision.action, asked

    def close(self) -> None:
        self._executor.shutdown(wait=False, cancel_futures=True)
