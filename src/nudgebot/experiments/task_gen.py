"""Random valid tasks: a random layout the arm reaches, 4–8 steps valid in sequence, and where the
person's hand goes at each step.

The layout is the sweep's (:data:`nudgebot.experiments.sweep.cases.CaseConfig` ``.layout``: 5–8
objects at least 15 cm apart in the band the arm reaches, a third of each category), kept only if
the arm can do every action each object's category allows (:func:`nudgebot.task.reach_check.check_scene_reach`)
and the simulated arm reaches every step in the state it comes in
(:func:`nudgebot.task.task_reach.check_task_reach`); otherwise it is drawn again.

The steps are what a person might want done with containers: an empty hand picks a container; a
full one puts it on a free place (one no container stands on) or pours it into another container
(tilt, then untilt over the same one); a container just put down is not picked again at once, nor
put back where it was just picked from, while there is another choice. The person's hand meanwhile goes to one of the scene's
objects or rests. Task ``i`` of a seed comes from ``SeedSequence(seed, spawn_key=(i,))`` alone, so
any one reruns by itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nudgebot.errors import NudgebotError
from nudgebot.experiments.dense import DenseLayoutConfig, dense_scene
from nudgebot.experiments.sweep.cases import CaseConfig
from nudgebot.task.actions import SemanticAction, Verb
from nudgebot.task.reach_check import check_scene_reach
from nudgebot.task.scene import Scene
from nudgebot.task.state import placements_of, scene_after
from nudgebot.task.task_file import Task, TaskStep
from nudgebot.task.task_reach import check_task_reach

MAX_DRAWS = 200


@dataclass(frozen=True)
class TaskGenConfig:
    """steps: (min, max) steps per task; pour_share: how often a full hand pours rather than puts down
    (when there is room for both tilt and untilt); hand_rest_share: how often the person's hand rests
    during a step; layout: the layouts drawn (the sweep's)."""

    steps: tuple[int, int] = (4, 8)
    pour_share: float = 0.3
    hand_rest_share: float = 0.25
    layout: DenseLayoutConfig = CaseConfig().layout

    def __post_init__(self) -> None:
        lo, hi = self.steps
        if isinstance(lo, bool) or isinstance(hi, bool) or not (isinstance(lo, int) and isinstance(hi, int)) \
                or not 1 <= lo <= hi:
            raise NudgebotError(f"TaskGenConfig.steps: expected integers 1 <= min <= max, got {self.steps!r}")
        for name in ("pour_share", "hand_rest_share"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise NudgebotError(f"TaskGenConfig.{name}: expected a share in [0, 1], got {value!r}")


def task_rng(seed: int, index: int) -> np.random.Generator:
    """Task ``index``'s own generator: the seed and the index alone decide it."""
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise NudgebotError(f"task seed: expected an integer >= 0, got {seed!r}")
    if isinstance(index, bool) or not isinstance(index, int) or index < 0:
        raise NudgebotError(f"task index: expected an integer >= 0, got {index!r}")
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index,)))


def _pick(rng: np.random.Generator, items: list):
    return items[int(rng.integers(len(items)))]


def _steps(scene: Scene, count: int, rng: np.random.Generator, config: TaskGenConfig) -> list[SemanticAction]:
    """``count`` actions valid one after the other from ``scene`` (see the module docstring)."""
    actions: list[SemanticAction] = []
    while len(actions) < count:
        held = scene.robot_holding
        containers = [o.name for o in scene.of_category("A") if o.name != held]
        if held is None:
            previous = actions[-1] if actions else None
            # not the container just put down: picking it again would undo the step
            choices = [n for n in containers if previous is None or previous.verb is not Verb.PLACE
                       or scene[n].position != scene[previous.item].position]
            action = SemanticAction(Verb.PICK, _pick(rng, choices or containers))
            actions.append(action)
        elif containers and len(actions) + 2 <= count and rng.random() < config.pour_share:
            target = _pick(rng, containers)
            actions += [SemanticAction(Verb.TILT, target), SemanticAction(Verb.UNTILT, target)]
            continue  # tilting moves nothing
        else:
            taken = {place for _, place in placements_of(scene) if place is not None}
            free = [o.name for o in scene.of_category("B") if o.name not in taken]
            if not free:
                raise NudgebotError("generated task: no free place to put the held container down")
            # not back where it was just picked from, if anywhere else is free
            elsewhere = [n for n in free if scene[n].position != scene[held].position]
            action = SemanticAction(Verb.PLACE, _pick(rng, elsewhere or free))
            actions.append(action)
        scene = scene_after(scene, action)
    return actions


def _hands(scene: Scene, count: int, rng: np.random.Generator, config: TaskGenConfig) -> list[str | None]:
    names = list(scene.names)
    return [None if rng.random() < config.hand_rest_share else _pick(rng, names) for _ in range(count)]


def generate_task(seed: int, index: int, config: TaskGenConfig = TaskGenConfig()) -> Task:
    """Generated task ``index`` of ``seed``, named ``generated <seed>-<index>`` (layouts the arm does not
    reach, or whose steps it does not, are drawn again)."""
    rng = task_rng(seed, index)
    name = f"generated {seed}-{index}"
    for _ in range(MAX_DRAWS):
        scene = dense_scene(rng, config.layout)
        if len(scene.of_category("A")) < 2 or len(scene.of_category("B")) < 2:
            continue  # nothing to pour into, or nowhere else to put a container down
        try:
            check_scene_reach(scene)
        except NudgebotError:
            continue
        count = int(rng.integers(config.steps[0], config.steps[1] + 1))
        hands = _hands(scene, count, rng, config)
        notes = [f"step {k + 1} of {count}" for k in range(count)]
        try:
            actions = _steps(scene, count, rng, config)
            task = Task(name, scene, tuple(TaskStep(a, h, n) for a, h, n in zip(actions, hands, notes)))
            return check_task_reach(task)
        except NudgebotError:
            continue
    raise NudgebotError(f"{name}: no layout the arm reaches with valid steps in {MAX_DRAWS} draws; expected a "
                        "layout config that allows one")


def generate_tasks(seed: int, count: int, config: TaskGenConfig = TaskGenConfig(), first: int = 0) -> list[Task]:
    """Tasks ``first`` … ``first + count − 1`` of ``seed``."""
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise NudgebotError(f"--tasks: expected an integer >= 1, got {count!r}")
    return [generate_task(seed, first + i, config) for i in range(count)]
