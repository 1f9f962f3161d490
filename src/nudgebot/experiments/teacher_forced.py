"""A task's planner queries as the person would see them if every earlier step went right (teacher
forcing), scored by a backend without a session: the rows the conformal calibration and its coverage
are measured on (docs/asking.md).

Episode 1 asks each step in the state the earlier steps leave (the arm at the last step's attractor,
holdings and placements as the steps imply, the person approaching what their hand heads for), with
the chat holding the earlier steps' prompts and the wanted replies. Episode 2 repeats the steps after
episode 1 in the same chat; each prompt then states the remembered action, as memory hint does once an
episode went by: for half of the steps (drawn by ``rng``) as an action the person let run, for the
others as a correction to it, the two forms a memory entry takes.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from nudgebot.planner.backends.base import Backend, PlannerRequest
from nudgebot.planner.prompts import PlannerState, hint_sentence, system_prompt, user_prompt
from nudgebot.robot.reach import reachable as arm_reaches
from nudgebot.robot.reach import rest_pose
from nudgebot.task.actions import ActionDictionary
from nudgebot.task.state import expected_state, planner_state, scene_after
from nudgebot.task.task_file import Task

COMPLETE_POSITION_M, COMPLETE_ANGLE_RAD = 0.02, 0.06   # the session's completion tolerances (SessionConfig)


def step_states(task: Task) -> list[PlannerState]:
    """One planner state per step of ``task``: the state its query sees after the earlier steps succeeded
    uncorrected (the arm resting at the last one's attractor; at its rest pose before the first)."""
    scene = task.scene
    dictionary = ActionDictionary(scene, reachable=arm_reaches)
    position, quat = rest_pose()
    last = {"action": None, "outcome": None, "correction": None, "executed": None}
    states = [planner_state(scene, last, None, dictionary, position, quat, COMPLETE_POSITION_M,
                            COMPLETE_ANGLE_RAD)]
    for k in range(1, len(task.steps)):
        wanted = task.steps[k - 1].wanted
        attractor = dictionary.to_ds(wanted)
        # while step k − 1 runs the person's hand already heads for step k's object (TaskPerson)
        state = expected_state(scene, wanted, False, attractor, task.steps[k].hand_toward, COMPLETE_POSITION_M,
                               COMPLETE_ANGLE_RAD, arm_reaches)
        scene = scene_after(scene, wanted)
        dictionary = ActionDictionary(scene, reachable=arm_reaches)
        states.append(state)
    return states


def score_task(backend: Backend, task: Task, rng: np.random.Generator,
               on_row: Callable[[dict], None] | None = None) -> list[dict]:
    """Both episodes of ``task`` through ``backend`` (see the module docstring): one row per query with
    the task, episode, step, whether the prompt was hinted, the wanted reply and every reply's score."""
    system = system_prompt(task.scene)
    chat: list[dict] = []
    rows: list[dict] = []
    states = step_states(task)
    for episode in (1, 2):
        for k, (step, state) in enumerate(zip(task.steps, states)):
            wanted = step.wanted
            hinted = episode == 2
            hint = hint_sentence(state, wanted, accepted=bool(rng.random() < 0.5)) if hinted else None
            prompt = user_prompt(state, hint)
            messages = tuple(chat) + ({"role": "user", "content": prompt},)
            choices = tuple(a.reply for a in state.valid_actions)
            reply = backend.complete(PlannerRequest(system, messages, choices, hinted))
            scores = (reply.meta or {}).get("scores")
            row = {"task": task.name, "episode": episode, "step": k, "hinted": hinted, "wanted": wanted.reply,
                   "scores": {str(c): float(v) for c, v in scores.items()} if isinstance(scores, dict) else None,
                   "chosen": reply.text.strip().splitlines()[0] if reply.text else ""}
            rows.append(row)
            if on_row is not None:
                on_row(row)
            chat += [{"role": "user", "content": prompt}, {"role": "assistant", "content": wanted.reply}]
    return rows
