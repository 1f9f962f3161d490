"""The paper's multi-step task, "cooking beans" (its Fig. 1 and Fig. 3), and a person who knows it.

The person wants the steps done in order. Whenever the robot starts an action
that is not the step they want next, they push (and if need be twist) the
robot's hand toward that step's attractor — the correction — and let go once
the robot heads there by itself. Their hand also moves about the kitchen
(reaching for the beans, adding them to the pot), which the robot perceives
through its hand-intent filter and the planner reads in its prompt.
"""

from __future__ import annotations

from dataclasses import dataclass

from nudgebot.scenario import PlannerSettings, PushRule, RunSettings, Scenario
from nudgebot.sim.human import HumanConfig, SimulatedHuman
from nudgebot.task.actions import SemanticAction, Verb
from nudgebot.task.scene import kitchen


@dataclass(frozen=True)
class TaskStep:
    wanted: SemanticAction          # what the person wants the robot to do
    hand_toward: str | None         # where the person's own hand goes meanwhile (None: at rest)
    note: str                       # what the step is for, for the report


COOKING_BEANS = (
    TaskStep(SemanticAction(Verb.PICK, "cooking pot"), "beans", "fetch the pot"),
    TaskStep(SemanticAction(Verb.PLACE, "on the stove"), "beans", "the pot goes on the stove"),
    TaskStep(SemanticAction(Verb.PICK, "gallon of water"), "cooking pot", "the person adds the beans"),
    TaskStep(SemanticAction(Verb.TILT, "cooking pot"), None, "pour the water"),
    TaskStep(SemanticAction(Verb.UNTILT, "cooking pot"), "cooking pot", "stop pouring; the person stirs"),
    TaskStep(SemanticAction(Verb.PLACE, "on the counter"), "on the counter", "put the gallon back"),
)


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
    """The kitchen with nothing held; the person's behaviour comes from :class:`TaskPerson`."""
    return Scenario(scene=kitchen(), planner=PlannerSettings(backend="local", memory="hint"), pushes=(), hand=(),
                    run=RunSettings(duration_s=duration_s, seed=seed), name="cooking_beans")


class TaskPerson(SimulatedHuman):
    """A simulated person who corrects the robot toward the next step of ``steps``.

    ``attractor_of(action) -> DSAction | None`` (set by the caller) gives a valid action's
    attractor in the current scene state.
    """

    def __init__(self, steps: tuple[TaskStep, ...] = COOKING_BEANS, force_n: float = 15.0, after_s: float = 0.6,
                 config: HumanConfig = HumanConfig()) -> None:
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
        if wanted is not None and (action == wanted or (
                self.attractor_of is not None and self.attractor_of(wanted) is not None
                and self.attractor_of(wanted) == self.attractor_of(action))):
            self.progress += 1

    def hand_goal(self, t: float) -> str | None:
        # While the robot works on a step the person already moves on to what comes next,
        # so the planner's next prompt sees where the person's hand is going.
        index = self.progress + 1 if self._acting else self.progress
        index = min(index, len(self.steps) - 1)
        return self.steps[index].hand_toward

