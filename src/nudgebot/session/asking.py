"""Asking by waiting (docs/asking.md): when the planner is unsure, the person's nudge chooses.

A decision's scores give a conformal prediction set (:mod:`nudgebot.planner.conformal`). With one
action in it (aliases of one motion count once) the robot acts. With several it asks: an ``asking``
event names the candidates, the arm holds compliant where it is, and the belief's candidates become the
candidates' attractors alone, so the particles a push replenishes are drawn only around them. A nudge —
an interaction of the correction watch that ends — chooses the candidate nearest the belief's estimate
(``asking_answered``); with no nudge begun within ``wait_s`` the robot takes the top one
(``asking_timed_out``). The executor then starts the chosen action; one other than the top goes to the
planner and its memory as the person's correction of the top.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from nudgebot.ds import DSAction, DSActionSet
from nudgebot.planner.conformal import AskConfig, Asker
from nudgebot.planner.planner import Decision
from nudgebot.planner.prompts import PlannerState
from nudgebot.session.correction import Outcome
from nudgebot.task.actions import ActionDictionary, SemanticAction


@dataclass
class Ask:
    """A question in progress: the candidates (the top first), the state they were chosen in, since when."""

    top: SemanticAction
    candidates: tuple[SemanticAction, ...]
    state: PlannerState
    t_start: float

    @property
    def texts(self) -> list[str]:
        return [a.text for a in self.candidates]


def ask_candidates(asker: Asker, decision: Decision, dictionary: ActionDictionary) -> tuple[SemanticAction, ...]:
    """The decision's prediction set as actions of ``dictionary``, the decision's action first, one per
    attractor (an alias of a kept motion is left out); () when the decision carries no scores."""
    if decision.action is None or not decision.scores:
        return ()
    by_reply = {a.reply: a for a in dictionary.semantic}
    kept: list[SemanticAction] = [decision.action]
    seen = {dictionary.index(decision.action)}
    for reply in asker.candidates(decision.scores, decision.hinted):
        action = by_reply.get(reply)
        if action is None or dictionary.index(action) in seen:
            continue
        seen.add(dictionary.index(action))
        kept.append(action)
    return tuple(kept)


def candidate_set(dictionary: ActionDictionary, candidates: tuple[SemanticAction, ...]) -> DSActionSet:
    """The candidates' DS actions (K,) as the belief's candidate set."""
    arrays = dictionary.arrays
    index = np.array([dictionary.index(a) for a in candidates])
    return DSActionSet(arrays.position[index], arrays.orientation[index], arrays.a_pos[index], arrays.a_rot[index])


def nearest_candidate(dictionary: ActionDictionary, candidates: tuple[SemanticAction, ...],
                      position: np.ndarray, orientation: np.ndarray) -> SemanticAction:
    """The candidate whose attractor is nearest the pose ``position`` (3,) m, ``orientation`` (4,) wxyz."""
    distances = dictionary.distances(position, orientation)
    return min(candidates, key=lambda a: float(distances[dictionary.index(a)]))


class AskingMode:
    """The executor's questions: when one begins (:meth:`begin`), and how the watch's verdicts end it
    (:meth:`step`). ``dictionary()`` gives the scene's actions now (they change as the world does);
    ``hold(ds)`` holds the arm compliant at a DS; ``answer(chosen, ask, t)`` starts the chosen candidate
    (the executor's)."""

    def __init__(self, config: AskConfig, events, dictionary: Callable[[], ActionDictionary], robot, belief,
                 watch, monitor, hold, answer) -> None:
        self.config, self.asker = config, Asker(config)
        self.events, self.dictionary, self.robot = events, dictionary, robot
        self.belief, self.watch, self.monitor = belief, watch, monitor
        self._hold, self._answer = hold, answer
        self.ask: Ask | None = None   # the question in progress

    def begin(self, top: SemanticAction, decision: Decision, state: PlannerState, t: float) -> bool:
        """Ask if ``decision``'s prediction set holds several actions (True: asked, the arm holds)."""
        candidates = ask_candidates(self.asker, decision, self.dictionary())
        if len(candidates) < 2:
            return False
        self.ask = Ask(top, candidates, state, t)
        self._hold_here()
        self.events.emit("asking", t, candidates=self.ask.texts, top=top, wait_s=self.config.wait_s)
        return True

    def _hold_here(self) -> None:
        """Hold compliant where the arm is, the belief's candidates the candidates' attractors alone."""
        pose = self.robot.read()
        self._hold(DSAction(pose.ee_position, pose.ee_quat))
        self.belief.set_candidates(candidate_set(self.dictionary(), self.ask.candidates))
        self.watch.reset()
        self.monitor.reset(1.0, settle=True)

    def step(self, t: float, c: float, outcome: Outcome, inter, tracked: DSAction) -> None:
        """The watch's verdict at ``t``, confidence ``c`` (``tracked``: where the belief's estimate has the arm go): a nudge (an
        interaction that ends) chooses the candidate nearest the estimate; with none begun within the wait,
        the top one."""
        ask, wait_s = self.ask, self.config.wait_s
        if outcome is Outcome.STARTED:
            self.events.emit("correction_started", t, action=ask.top, confidence=round(c, 3),
                             contact=True, force_n=round(self.watch.force_n, 2), asking=True)
        elif outcome is Outcome.OVER:
            chosen = nearest_candidate(self.dictionary(), ask.candidates, tracked.position, tracked.orientation)
            self.events.emit("asking_answered", t, action=chosen, candidates=ask.texts, top=ask.top,
                             waited_s=round(t - ask.t_start, 3), pushed_s=round(inter.pushed_s, 3))
            self._end(chosen, t)
        elif outcome is Outcome.BUMP:
            self._hold_here()   # nothing chosen: hold where the arm is and wait on
        elif outcome is Outcome.IDLE or t - ask.t_start >= 2.0 * wait_s:
            # a push that moves the arm toward none of the candidates (or has not chosen one in twice the
            # wait): the person means another action. Its force stays out of the bias (it is the person's);
            # the top one starts, and the push goes on as a correction of it, among every action
            reason = "the nudge chose none of them" + ("" if outcome is Outcome.IDLE else " in time")
            self.events.emit("asking_timed_out", t, action=ask.top, candidates=ask.texts,
                             waited_s=round(t - ask.t_start, 3), reason=reason)
            self._end(ask.top, t)
        elif self.watch.interaction is None and t - ask.t_start >= wait_s:
            self.events.emit("asking_timed_out", t, action=ask.top, candidates=ask.texts,
                             waited_s=round(t - ask.t_start, 3))
            self._end(ask.top, t)

    def _end(self, chosen: SemanticAction, t: float) -> None:
        ask, self.ask = self.ask, None
        self._answer(chosen, ask, t)
