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

import numpy as np

from nudgebot.ds import DSActionSet
from nudgebot.planner.conformal import Asker
from nudgebot.planner.planner import Decision
from nudgebot.planner.prompts import PlannerState
from nudgebot.task.actions import ActionDictionary, SemanticAction


@dataclass
class Ask:
    """A question in progress: the candidates (the top first), the state they were chosen in, since when."""

    top: SemanticAction
    candidates: tuple[SemanticAction, ...]
    state: PlannerState
    t_start: float
    nudged: bool = False       # an interaction has begun since the question was asked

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
