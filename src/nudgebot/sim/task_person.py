"""A multi-step task (a task file, docs/tasks.md; by default the paper's "cooking beans", its Fig. 1
and Fig. 3), and a person who knows it.

The person wants the steps done in order. Whenever the robot starts an action
that is not the step they want next, they push (and if need be twist) the
robot's hand toward that step's attractor — the correction — and let go once
the robot heads there by itself. While the wrong action keeps running (the
push was not taken for a correction) they push again after a short pause,
firmer each time, up to ``TASK_PERSON.repushes`` times. Their hand also moves about the kitchen
(reaching for the beans, adding them to the pot), which the robot perceives
through its hand-intent filter and the planner reads in its prompt.
"""

from __future__ import annotations

from nudgebot.scenario import PlannerSettings, PushRule, RunSettings, Scenario
from nudgebot.sim.human import HumanConfig, SimulatedHuman
from nudgebot.task.actions import SemanticAction
from nudgebot.task.task_file import Task, TaskStep, builtin_tasks, load_task

__all__ = ["COOKING_BEANS", "COOKING_TASK", "TASK_PERSON", "TaskPerson", "TaskStep", "cooking_scenario", "cooking_session",
           "task_scenario"]

# The built-in task file src/nudgebot/tasks/cooking_beans.toml: the default of `nudgebot demo --task`.
COOKING_TASK: Task = load_task(builtin_tasks()["cooking_beans"])
COOKING_BEANS: tuple[TaskStep, ...] = COOKING_TASK.steps


# A person who keeps correcting while the robot does the wrong thing: pushes again 0.3 s after the robot
# turns away from where they want it, each time half again as firm, three times at most.
TASK_PERSON = HumanConfig(repushes=3, repush_firmer=1.5, repush_after_s=0.3)


def cooking_session(scenario: Scenario, events, steps: tuple[TaskStep, ...] = COOKING_BEANS, **build_options):
    """A session of ``scenario`` whose person wants ``steps`` done (a :class:`TaskPerson` aimed through
    the session's own dictionary); ``events`` and ``build_options`` as for
    :func:`~nudgebot.sim.build.build_session`. The viewer's default run."""
    from nudgebot.sim.build import build_session  # on use: a session loads MuJoCo

    person = TaskPerson(steps)
    session = build_session(scenario, events, human=person, **build_options)
    person.attractor_of = session.attractor
    return session


def cooking_scenario(duration_s: float = 240.0, seed: int = 0) -> Scenario:
    """The cooking task's kitchen with nothing held; the person's behaviour comes from :class:`TaskPerson`."""
    return task_scenario(COOKING_TASK, duration_s, seed)


def task_scenario(task: Task, duration_s: float = 240.0, seed: int = 0, memory: str = "hint") -> Scenario:
    """A scenario of ``task``'s scene (its holdings included) on the embedded model; no scripted pushes
    or hand: the person's behaviour comes from :class:`TaskPerson`. Named after the task."""
    return Scenario(scene=task.scene, planner=PlannerSettings(backend="local", memory=memory), pushes=(), hand=(),
                    run=RunSettings(duration_s=duration_s, seed=seed), name=task.name.replace(" ", "_"))


class TaskPerson(SimulatedHuman):
    """A simulated person who corrects the robot toward the next step of ``steps``.

    ``attractor_of(action) -> DSAction | None`` (set by the caller) gives a valid action's
    attractor in the current scene state.
    """

    def __init__(self, steps: tuple[TaskStep, ...] = COOKING_BEANS, force_n: float = 15.0, after_s: float = 0.6,
                 config: HumanConfig = TASK_PERSON) -> None:
        super().__init__((), (), config)
        self.steps = steps
        self.force_n = force_n
        self.after_s = after_s
        self.progress = 0
        self.attractor_of = None
        self._acting = False  # an action of the current step has started

    @property
    def done(self) -> bool:
        return self.progress >= len(self.steps)

    @property
    def wanted(self) -> SemanticAction | None:
        return None if self.done else self.steps[self.progress].wanted

    def on_action_started(self, action: SemanticAction, t: float, aim_of) -> None:
        self._finish(t)
        self._acting = True
        wanted = self.wanted
        if wanted is None or action == wanted or self.attractor_of is None:
            return
        target = self.attractor_of(wanted)
        if target is None or target == self.attractor_of(action):  # not possible from here, or another
            return                                                  # name of the same motion (an alias)
        rule = PushRule(when=action, to=wanted.item, force_n=self.force_n, after_s=self.after_s)
        self.arm(rule, t, target.position, target.orientation)

    def on_action_completed(self, action: SemanticAction, t: float) -> None:
        self._finish(t)
        self._acting = False
        wanted = self.wanted
        if wanted is None:
            return
        if action == wanted:
            self.progress += 1
        elif self.attractor_of is not None:
            aim = self.attractor_of(wanted)
            if aim is not None and aim == self.attractor_of(action):  # another name of the same motion
                self.progress += 1

    def hand_goal(self, t: float) -> str | None:
        # While the robot works on a step the person already moves on to what comes next,
        # so the planner's next prompt sees where the person's hand is going.
        index = self.progress + 1 if self._acting else self.progress
        index = min(index, len(self.steps) - 1)
        return self.steps[index].hand_toward

