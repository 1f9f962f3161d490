"""Task files: the built-in cooking task, refusals that name the field, and round trips."""

import json
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nudgebot.errors import NudgebotError
from nudgebot.task.actions import SemanticAction, Verb, valid_actions
from nudgebot.task.scene import kitchen
from nudgebot.task.state import scene_after
from nudgebot.task.task_file import Task, TaskStep, builtin_tasks, load_task, resolve_task, task_from_mapping

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "tasks"

# The cooking task as it was written in code before it became a file.
OLD_COOKING_BEANS = (
    TaskStep(SemanticAction(Verb.PICK, "cooking pot"), "beans", "fetch the pot"),
    TaskStep(SemanticAction(Verb.PLACE, "on the stove"), "beans", "the pot goes on the stove"),
    TaskStep(SemanticAction(Verb.PICK, "gallon of water"), "cooking pot", "the person adds the beans"),
    TaskStep(SemanticAction(Verb.TILT, "cooking pot"), None, "pour the water"),
    TaskStep(SemanticAction(Verb.UNTILT, "cooking pot"), "cooking pot", "stop pouring; the person stirs"),
    TaskStep(SemanticAction(Verb.PLACE, "on the counter"), "on the counter", "put the gallon back"),
)


def test_the_built_in_cooking_task_is_the_old_cooking_beans_in_the_kitchen():
    task = resolve_task("cooking_beans")
    assert task.steps == OLD_COOKING_BEANS
    assert task.scene == kitchen() and task.name == "cooking beans"
    assert "cooking_beans" in builtin_tasks()


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.toml")), ids=lambda p: p.stem)
def test_the_example_tasks_load(path):
    task = load_task(path)
    assert len(task.steps) >= 4 and task.wanted != tuple(s.wanted for s in OLD_COOKING_BEANS)


def _toml(value, key=None) -> str:
    """A minimal TOML writer for task tables (strings, numbers, bools, lists, tables, arrays of tables)."""
    def scalar(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (int, float)):
            return repr(v)
        if isinstance(v, str):
            return json.dumps(v)
        return "[" + ", ".join(scalar(x) for x in v) + "]"

    lines, tables = [], []
    for k, v in value.items():
        if isinstance(v, dict):
            tables.append(f"[{k}]\n" + "".join(f"{kk} = {scalar(vv)}\n" for kk, vv in v.items()))
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            tables += [f"[[{k}]]\n" + "".join(f"{kk} = {scalar(vv)}\n" for kk, vv in item.items()) for item in v]
        else:
            lines.append(f"{k} = {scalar(v)}\n")
    return "".join(lines) + "\n".join(tables)


BASE = {"name": "t", "scene": "kitchen", "steps": [
    {"action": "pick 'cooking pot'"}, {"action": "place 'on the stove'"}, {"action": "pick 'gallon of water'"},
    {"action": "tilt 'cooking pot'", "hand": "beans"}]}


def _with(path: tuple, value):
    data = json.loads(json.dumps(BASE))
    target = data
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    return data


@pytest.mark.parametrize("data, field, expected", [
    ({**BASE, "robots": {}}, "task: unknown field(s) ['robots']", "expected some of"),
    (_with(("steps", 1, "hands"), "beans"), "steps[1]: unknown field(s) ['hands']", "expected some of"),
    (_with(("steps", 2, "action"), "grab the gallon"), "steps[2].action:", "unknown action 'grab'"),
    (_with(("steps", 2, "action"), "pick"), "steps[2].action:", "expected the form verb 'item'"),
    (_with(("steps", 2, "action"), 3), "steps[2].action:", "expected an action like"),
    (_with(("steps", 2, "action"), "pick 'frying pan'"), "steps[2].action: unknown object 'frying pan'",
     "expected one of"),
    (_with(("steps", 2, "action"), "place 'in the sink'"), "steps[2].action: place 'in the sink' is not valid",
     "expected one of: pick 'gallon of water'"),
    (_with(("steps", 1, "action"), "pick 'cooking pot'"), "steps[1].action: pick 'cooking pot' is not valid "
     "when the robot holds 'cooking pot'", "place 'on the stove'"),
    (_with(("steps", 3, "hand"), "salt"), "steps[3].hand: unknown object 'salt'", "expected one of"),
    (_with(("steps", 3, "note"), 7), "steps[3].note:", "expected a non-empty string"),
    (_with(("steps",), []), "steps:", "expected at least one [[steps]]"),
    (_with(("robot",), {"holding": "beans"}), "task: robot_holding: 'beans' is category C", "category-A"),
    (_with(("robot",), {"hand": True}), "robot: unknown field(s) ['hand']", "expected holding"),
    (_with(("scene",), "garage"), "task: scene expected one of ['kitchen']", "garage"),
    (_with(("steps", 1, "action"), "pick 'cooking pot'") | {"steps": [{"action": "move 'beans'"},
                                                                      {"action": "move 'beans'"}]},
     "steps[1].action: move 'beans' repeats the step before", "already there"),
])
def test_a_bad_task_file_is_refused_with_one_line_naming_the_field(tmp_path, data, field, expected):
    path = tmp_path / "bad.toml"
    path.write_text(_toml(data))
    with pytest.raises(NudgebotError) as error:
        load_task(path)
    message = str(error.value)
    assert message.startswith(f"{path}: {field}"), message
    assert expected in message and "\n" not in message


def test_invalid_toml_and_a_missing_file_are_one_line_errors(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("name = \n")
    with pytest.raises(NudgebotError, match="invalid TOML"):
        load_task(path)
    with pytest.raises(NudgebotError, match="file not found"):
        resolve_task(str(tmp_path / "missing.toml"))
    with pytest.raises(NudgebotError, match="unknown built-in task 'no_such_task'"):
        resolve_task("no_such_task")


def test_a_task_built_in_code_is_checked_as_a_file_is():
    with pytest.raises(NudgebotError, match=r"steps\[0\]\.action: place 'on the stove' is not valid"):
        Task("t", kitchen(), (TaskStep(SemanticAction(Verb.PLACE, "on the stove")),))
    with pytest.raises(NudgebotError, match=r"steps\[0\]\.hand: unknown object 'salt'"):
        Task("t", kitchen(), (TaskStep(SemanticAction(Verb.PICK, "cooking pot"), "salt"),))
    with pytest.raises(NudgebotError, match="TaskStep.wanted"):
        TaskStep("pick 'cooking pot'")


def test_the_states_follow_the_steps_and_first_cuts_the_task():
    task = resolve_task("cooking_beans")
    states = task.states
    assert len(states) == len(task.steps) + 1
    assert states[2].robot_holding is None and states[2]["cooking pot"].position == kitchen()["on the stove"].position
    assert task.first(2).steps == task.steps[:2]
    with pytest.raises(NudgebotError, match="expected 1–6 steps"):
        task.first(7)


@st.composite
def valid_sequences(draw):
    """A random kitchen task: each step drawn from the actions valid where the earlier ones lead."""
    scene = kitchen().with_holdings(robot=draw(st.sampled_from([None, "cooking pot", "gallon of water"])))
    start, steps, previous = scene, [], None
    for _ in range(draw(st.integers(1, 7))):
        choices = [a for a in valid_actions(scene) if a != previous]
        action = draw(st.sampled_from(choices))
        hand = draw(st.one_of(st.none(), st.sampled_from(scene.names)))
        note = draw(st.sampled_from(["", "a note", "pour; then 'stir' \"well\""]))
        steps.append(TaskStep(action, hand, note))
        scene, previous = scene_after(scene, action), action
    return Task("random task", start, tuple(steps))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(task=valid_sequences())
def test_random_valid_sequences_written_as_task_files_load_and_round_trip(tmp_path, task):
    path = tmp_path / "random.toml"
    path.write_text(_toml(task.to_mapping()))
    loaded = load_task(path)
    assert loaded == task
    assert task_from_mapping(loaded.to_mapping()) == task


@pytest.mark.parametrize("body, message", [
    ('name = "tea\\u001b[2J"\nscene = "kitchen"\n[[steps]]\naction = "pick \'cooking pot\'"\n',
     r"task.name: expected a non-empty string of printable text on one line, got 'tea\\x1b\[2J'"),
    ('scene = "kitchen"\n[[steps]]\naction = "pick \'cooking pot\'"\nnote = "a\\nb"\n',
     r"steps\[0\].note: expected a non-empty string of printable text on one line"),
    ('scene = "kitchen"\n[[objects]]\nname = "pan\\u0000"\ncategory = "A"\nposition = [0.5, 0.3, 0.0]\n'
     '[[steps]]\naction = "pick \'cooking pot\'"\n', r"got 'pan\\x00'"),
    ('scene = "kitchen"\n[[steps]]\nhand = "beans"\n', r"steps\[0\].action: missing; expected an action like"),
])
def test_names_and_notes_are_printable(tmp_path, body, message):
    path = tmp_path / "t.toml"
    path.write_text(body)
    with pytest.raises(NudgebotError, match=message) as info:
        load_task(path)
    assert str(info.value).startswith(f"{path}: ") and str(info.value).isprintable()
