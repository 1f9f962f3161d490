"""Can the simulated arm do every step of a task? Refused at load, naming the step.

A task file is checked where it is parsed (:mod:`nudgebot.task.task_file`) for what the task layer
knows: each step valid in the state the earlier steps lead to, every attractor inside the arm's band.
Whether the simulated iiwa can follow a DS from its rest pose to a step's attractor is the robot's
kinematics (:func:`nudgebot.robot.reach.why_unreachable`), the same check by which the session keeps
unreachable actions from the planner (:attr:`nudgebot.session.session.Session.unreachable_actions`): a
step it fails would never be offered, and the person would wait for it forever.
"""

from __future__ import annotations

from nudgebot.errors import NudgebotError
from nudgebot.robot.reach import why_unreachable
from nudgebot.task.actions import attractor_for
from nudgebot.task.task_file import Task


def check_task_reach(task: Task, where: str | None = None) -> Task:
    """``task`` if the simulated arm can reach every step's attractor in the state it comes in; else a
    NudgebotError naming the step (prefixed with ``where``, e.g. the file, if given)."""
    for i, (step, scene) in enumerate(zip(task.steps, task.states)):
        target = attractor_for(step.wanted, scene)
        why = why_unreachable(target.position, target.orientation)
        if why is not None:
            prefix = f"{where}: " if where else ""
            raise NudgebotError(f"{prefix}steps[{i}].action: {step.wanted.text} is {why}; expected a step the "
                                f"simulated arm can reach")
    return task
