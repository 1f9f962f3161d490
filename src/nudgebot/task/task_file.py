"""Task files: a multi-step task the simulated person wants done, in order (docs/tasks.md).

A task is a scene (what stands where, what the robot holds at the start) and its
steps: the action the person wants next, where their own hand goes meanwhile, and
a note for the report. Every step must be a valid action in the state the earlier
steps lead to (:func:`~nudgebot.task.state.scene_after`), so a task that cannot be
done is refused at load — with one line naming the field — never halfway through
an episode. Whether the arm can reach each step is the simulator's question
(:func:`nudgebot.task.task_reach.check_task_reach`); this module is pure.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from nudgebot._checks import check_keys
from nudgebot.errors import NudgebotError
from nudgebot.files import load_toml_file
from nudgebot.task.actions import ActionDictionary, SemanticAction, parse_action_in, valid_actions
from nudgebot.task.scene import Scene, packaged_toml_files, scene_from_mapping
from nudgebot.task.state import scene_after

TASK_FILE = "a TOML task file (docs/tasks.md)"
TASK_KEYS = {"name", "scene", "objects", "robot", "human", "steps"}
STEP_KEYS = {"action", "hand", "note"}


@dataclass(frozen=True)
class TaskStep:
    """One step: ``wanted``, the action the person wants the robot to do; ``hand_toward``, the object the
    person's own hand goes to meanwhile (None: at rest); ``note``, what the step is for (the report's)."""

    wanted: SemanticAction
    hand_toward: str | None = None
    note: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.wanted, SemanticAction):
            raise NudgebotError(f"TaskStep.wanted: expected a SemanticAction, got {type(self.wanted).__name__}")
        if self.hand_toward is not None and (not isinstance(self.hand_toward, str) or not self.hand_toward.strip()):
            raise NudgebotError(f"TaskStep.hand_toward: expected an object name or None, got {self.hand_toward!r}")
        if not isinstance(self.note, str) or not self.note.isprintable():
            raise NudgebotError(f"TaskStep.note: expected a line of printable text, got {self.note!r}")


@dataclass(frozen=True)
class Task:
    """A scene and the steps the person wants done in it, in order; checked on construction."""

    name: str
    scene: Scene
    steps: tuple[TaskStep, ...]

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip() or not self.name.isprintable():
            raise NudgebotError(f"name: expected a non-empty string of printable text on one line, got {self.name!r}")
        if not isinstance(self.scene, Scene):
            raise NudgebotError(f"scene: expected a Scene, got {type(self.scene).__name__}")
        steps = tuple(self.steps) if isinstance(self.steps, (list, tuple)) else None
        if not steps:
            raise NudgebotError(f"steps: expected at least one [[steps]] entry, got {self.steps!r}")
        object.__setattr__(self, "steps", steps)
        for i, step in enumerate(steps):
            if not isinstance(step, TaskStep):
                raise NudgebotError(f"steps[{i}]: expected a TaskStep, got {type(step).__name__}")
        states = self.states  # raises, naming the step, if one is not valid where it comes
        for i, (step, before) in enumerate(zip(steps, states)):
            if step.hand_toward is not None and step.hand_toward not in before:
                raise NudgebotError(f"steps[{i}].hand: unknown object {step.hand_toward!r}; "
                                    f"expected one of {sorted(before.names)}")

    @property
    def wanted(self) -> tuple[SemanticAction, ...]:
        """The steps' actions, in order."""
        return tuple(step.wanted for step in self.steps)

    @property
    def states(self) -> tuple[Scene, ...]:
        """The scene before each step (and, last, after the final one), each step assumed to succeed."""
        scene, states = self.scene, [self.scene]
        for i, step in enumerate(self.steps):
            check_step(scene, step.wanted, f"steps[{i}].action",
                       previous=self.steps[i - 1].wanted if i else None)
            scene = scene_after(scene, step.wanted)
            states.append(scene)
        return tuple(states)

    def first(self, n: int) -> "Task":
        """The task cut to its first ``n`` steps (1 ≤ n ≤ len(steps))."""
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= len(self.steps):
            raise NudgebotError(f"Task.first: expected 1–{len(self.steps)} steps, got {n!r}")
        return Task(self.name, self.scene, self.steps[:n])

    def to_mapping(self) -> dict[str, Any]:
        """The task as a task file's table (every object listed; inverse of :func:`task_from_mapping`)."""
        data: dict[str, Any] = {"name": self.name, "objects": [
            {"name": o.name, "category": o.category, "position": list(o.position), "heavy": o.heavy,
             "mass_kg": o.mass_kg} for o in self.scene.objects]}
        if self.scene.robot_holding is not None:
            data["robot"] = {"holding": self.scene.robot_holding}
        if self.scene.human_holding is not None:
            data["human"] = {"holding": self.scene.human_holding}
        data["steps"] = [{"action": s.wanted.text, **({"hand": s.hand_toward} if s.hand_toward else {}),
                          **({"note": s.note} if s.note else {})} for s in self.steps]
        return data


def check_step(scene: Scene, action: SemanticAction, where: str, previous: SemanticAction | None = None) -> None:
    """Raise unless ``action`` is valid in ``scene`` (and the dictionary of ``scene`` can be built: every
    attractor inside the arm's band); ``previous``: the step before, which it may not repeat (the arm
    is already there, so it would never be offered)."""
    try:
        ActionDictionary(scene)
    except NudgebotError as error:
        raise NudgebotError(f"{where}: in the state this step starts from, {error}") from None
    valid = valid_actions(scene)
    if action not in valid:
        held = scene.robot_holding
        raise NudgebotError(
            f"{where}: {action.text} is not valid when the robot holds {repr(held) if held else 'nothing'}; "
            f"expected one of: {', '.join(a.text for a in valid)}")
    if action == previous:
        raise NudgebotError(f"{where}: {action.text} repeats the step before; the arm is already there")


def _text(table: Mapping[str, Any], key: str, where: str) -> str | None:
    value = table.get(key)
    if value is not None and (not isinstance(value, str) or not value.strip() or not value.isprintable()):
        raise NudgebotError(f"{where}.{key}: expected a non-empty string of printable text on one line, got {value!r}")
    return value


def _steps(raw: Any, scene: Scene) -> tuple[TaskStep, ...]:
    if not isinstance(raw, list) or not raw:
        raise NudgebotError("steps: expected at least one [[steps]] table with action = \"verb 'object'\"")
    steps = []
    for i, table in enumerate(raw):
        where = f"steps[{i}]"
        if not isinstance(table, Mapping):
            raise NudgebotError(f"{where}: expected a table with action, hand, note")
        check_keys(table, STEP_KEYS, where)
        action = parse_action_in(table.get("action"), f"{where}.action", scene, example="place 'on the stove'")
        hand = _text(table, "hand", where)
        if hand is not None and hand not in scene:
            raise NudgebotError(f"{where}.hand: unknown object {hand!r}; expected one of {sorted(scene.names)}")
        steps.append(TaskStep(action, hand, _text(table, "note", where) or ""))
    return tuple(steps)


def task_from_mapping(data: Mapping[str, Any], name: str = "task") -> Task:
    """A task from a parsed task file (``name`` if the file gives none); every problem a NudgebotError
    naming the field."""
    if not isinstance(data, Mapping):
        raise NudgebotError("task: expected a TOML table")
    check_keys(data, TASK_KEYS, "task")
    for who in ("robot", "human"):  # human.holding: the robot's heavy item too, for a task begun in co-carry
        table = data.get(who, {})
        if isinstance(table, Mapping) and set(table) - {"holding"}:
            raise NudgebotError(f"{who}: unknown field(s) {sorted(set(table) - {'holding'})}; expected holding")
    scene = scene_from_mapping({k: v for k, v in data.items() if k in {"scene", "objects", "robot", "human"}},
                               where="task")
    title = _text(data, "name", "task") or name
    return Task(title, scene, _steps(data.get("steps"), scene))


def load_task(path: str | Path) -> Task:
    """Load and check a task file; every problem is a one-line NudgebotError starting with the path."""
    return load_toml_file(path, task_from_mapping, TASK_FILE)


def builtin_tasks() -> dict[str, Path]:
    """The task files shipped in the package, by name."""
    return packaged_toml_files("tasks")


def resolve_task(text: str) -> Task:
    """A path to a task file, or the name of a built-in one."""
    if Path(text).suffix == ".toml" or Path(text).exists():
        return load_task(text)
    tasks = builtin_tasks()
    if text not in tasks:
        raise NudgebotError(f"--task: unknown built-in task {text!r}; expected a .toml file or one of {sorted(tasks)}")
    return load_task(tasks[text])
