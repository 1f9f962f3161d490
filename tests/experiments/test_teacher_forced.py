"""Teacher-forced planner queries of a task: each step asked in the state the earlier steps leave."""

import numpy as np
import pytest

from nudgebot.experiments.task_gen import generate_task
from nudgebot.experiments.teacher_forced import score_task, step_states
from nudgebot.planner.backends.scripted import ScriptedBackend
from nudgebot.sim.task_person import COOKING_TASK
from nudgebot.task.state import placements_of


@pytest.mark.parametrize("task", [COOKING_TASK, generate_task(1000, 3)], ids=["cooking", "generated"])
def test_each_step_is_offered_in_the_state_the_earlier_steps_leave(task):
    states = step_states(task)
    assert len(states) == len(task.steps)
    for k, (step, state, scene) in enumerate(zip(task.steps, states, task.states)):
        assert step.wanted in state.valid_actions
        assert (state.robot_holding, state.placements) == (scene.robot_holding, placements_of(scene))
        if k == 0:
            assert state.last_action is None and state.human_approaching is None
        else:
            previous = task.steps[k - 1].wanted
            assert (state.last_action, state.last_outcome, state.correction) == (previous, "succeeded", None)
            assert state.human_approaching == step.hand_toward
            assert previous not in state.valid_actions  # the arm is at its attractor: not offered again


def test_two_episodes_with_the_wanted_replies_in_the_chat_and_hints_in_the_second():
    task = COOKING_TASK
    n = len(task.steps)
    backend = ScriptedBackend(["# Move ; beans &"] * (2 * n),
                              scores=[{"# Move ; beans &": 0.0}] * (2 * n))
    rows = score_task(backend, task, np.random.default_rng(0))
    assert [(r["episode"], r["step"], r["hinted"]) for r in rows] == (
        [(1, k, False) for k in range(n)] + [(2, k, True) for k in range(n)])
    last = backend.requests[-1]
    assert len(last.messages) == 2 * (2 * n - 1) + 1
    # the chat holds the wanted replies, not the backend's
    assert [m["content"] for m in last.messages if m["role"] == "assistant"][:n] == [s.wanted.reply for s in task.steps]
    assert "Last time in this same situation" in last.messages[-1]["content"] and last.hinted
    assert rows[0]["scores"] == {"# Move ; beans &": 0.0} and rows[0]["wanted"] == task.steps[0].wanted.reply
