"""Generated tasks: a layout the arm reaches, 4–8 steps valid one after the other, the person's hand."""

from __future__ import annotations

import pytest

from nudgebot.errors import NudgebotError
from nudgebot.experiments.task_gen import TaskGenConfig, generate_task, generate_tasks
from nudgebot.task.actions import Verb, valid_actions
from nudgebot.task.reach_check import check_scene_reach
from nudgebot.task.task_file import Task, task_from_mapping
from nudgebot.task.task_reach import check_task_reach


@pytest.fixture(scope="module")
def tasks() -> list[Task]:
    return generate_tasks(3, 4)


def test_each_generated_task_is_valid_in_sequence_reachable_and_within_4_to_8_steps(tasks):
    for task in tasks:
        assert 4 <= len(task.steps) <= 8
        check_scene_reach(task.scene)
        check_task_reach(task)
        for step, before in zip(task.steps, task.states):
            assert step.wanted in valid_actions(before)
            assert step.hand_toward is None or step.hand_toward in before
        # pouring comes in pairs over one container
        for k, step in enumerate(task.steps):
            if step.wanted.verb is Verb.TILT and k + 1 < len(task.steps):
                assert task.steps[k + 1].wanted.verb is Verb.UNTILT
                assert task.steps[k + 1].wanted.item == step.wanted.item
        # the task survives the task file's form
        assert task_from_mapping(task.to_mapping()).steps == task.steps


def test_a_task_depends_on_its_seed_and_index_alone(tasks):
    assert generate_task(3, 2) == tasks[2]
    assert generate_tasks(3, 2, first=2) == tasks[2:]
    assert generate_task(4, 2) != tasks[2]


def test_a_full_hand_puts_down_only_on_a_free_place(tasks):
    for task in tasks:
        for step, before in zip(task.steps, task.states):
            if step.wanted.verb is Verb.PLACE:
                spot = before[step.wanted.item].position
                others = [o for o in before.of_category("A") if o.name != before.robot_holding]
                assert all(o.position != spot for o in others)


def test_bad_settings_are_refused():
    with pytest.raises(NudgebotError, match="steps"):
        TaskGenConfig(steps=(5, 4))
    with pytest.raises(NudgebotError, match="pour_share"):
        TaskGenConfig(pour_share=1.5)
    with pytest.raises(NudgebotError, match="seed"):
        generate_task(-1, 0)
    with pytest.raises(NudgebotError, match="--tasks"):
        generate_tasks(0, 0)
