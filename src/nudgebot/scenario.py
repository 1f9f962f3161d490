"""Scenario files: a scene, a planner, a simulated person and run settings (docs/scenarios.md).

Everything is validated at load, field by field, so that a bad file is refused
with one line naming the field — never a flailing arm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping

from nudgebot._checks import check_keys
from nudgebot.errors import NudgebotError
from nudgebot.files import load_toml_file, shown
from nudgebot.planner.conformal import AskConfig
from nudgebot.task.actions import ActionDictionary, SemanticAction, parse_action_in, valid_actions
from nudgebot.task.scene import Scene, packaged_toml_files, scene_from_mapping
from nudgebot.task.state import scene_after

SCENARIO_FILE = "a TOML scenario file (docs/scenarios.md)"

MEMORY_MODES = ("off", "hint", "override")
MAX_HUMAN_FORCE_N = 100.0


def _number(table: Mapping[str, Any], key: str, where: str, default: float | None = None, *,
            minimum: float | None = None, maximum: float | None = None, positive: bool = False) -> float:
    if key not in table:
        if default is None:
            raise NudgebotError(f"{where}.{key}: missing; expected a number")
        return default
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise NudgebotError(f"{where}.{key}: expected a finite number, got {value!r}")
    if positive and value <= 0:
        raise NudgebotError(f"{where}.{key}: expected a number > 0, got {value!r}")
    if minimum is not None and value < minimum:
        raise NudgebotError(f"{where}.{key}: expected a number >= {minimum:g}, got {value!r}")
    if maximum is not None and value > maximum:
        raise NudgebotError(f"{where}.{key}: expected a number <= {maximum:g}, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class PushRule:
    """When the robot starts ``when``, the person pushes toward ``to``.

    force_n: peak force, N; after_s: delay after the action starts, s;
    duration_s: a bump of this length instead of pushing until satisfied (None);
    direction: a bump's unit direction (3,) world instead of toward ``to`` (None).
    """

    when: SemanticAction
    to: str
    force_n: float = 15.0
    after_s: float = 0.5
    duration_s: float | None = None
    ramp_s: float = 0.3
    direction: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class HandWaypoint:
    """From ``at_s`` seconds on, the person's hand moves toward ``toward``."""

    at_s: float
    toward: str


@dataclass(frozen=True)
class PlannerSettings:
    backend: str = "scripted"
    replies: tuple[str, ...] = ()
    memory: str = "hint"
    options: Mapping[str, Any] = field(default_factory=dict)  # backend keyword options
    ask: AskConfig | None = None   # asking by waiting (docs/asking.md; `--ask`); None: off


@dataclass(frozen=True)
class RunSettings:
    duration_s: float = 30.0
    seed: int = 0
    belief_hz: float = 100.0
    particles: int = 300


@dataclass(frozen=True)
class Scenario:
    """scene: objects and holdings; pushes and hand: the simulated person's; gripper: the arm has a hand
    that grasps (``[robot] hand = true``: a real arm's pick closes it, place opens it)."""

    scene: Scene
    planner: PlannerSettings
    pushes: tuple[PushRule, ...]
    hand: tuple[HandWaypoint, ...]
    run: RunSettings
    name: str = "scenario"
    gripper: bool = False
    source: str = ""  # the file it was loaded from, as printed (what later checks' messages start with)


def _object_name(value: Any, where: str, scene: Scene) -> str:
    if value is None:
        raise NudgebotError(f"{where}: missing; expected an object name, one of {sorted(scene.names)}")
    if not isinstance(value, str) or value not in scene:
        raise NudgebotError(f"{where}: unknown object {value!r}; expected one of {sorted(scene.names)}")
    return value


def _pushes(raw: Any, scene: Scene) -> tuple[PushRule, ...]:
    if not isinstance(raw, list):
        raise NudgebotError("human.push: expected an array of tables [[human.push]]")
    rules = []
    for i, table in enumerate(raw):
        where = f"human.push[{i}]"
        if not isinstance(table, Mapping):
            raise NudgebotError(f"{where}: expected a table with when, to, force_n")
        check_keys(table, {"when", "to", "force_n", "after_s", "duration_s", "ramp_s", "direction"}, where)
        when = parse_action_in(table.get("when"), f"{where}.when", scene)
        direction = _direction(table, where) if "direction" in table else None
        # a bump with a direction aims nowhere: its object names the push, by default the action's own
        to = _object_name(table.get("to", when.item if direction else None), f"{where}.to", scene)
        duration = None
        if "duration_s" in table:
            duration = _number(table, "duration_s", where, positive=True)
        elif direction is not None:
            raise NudgebotError(f"{where}.direction: only a bump has a fixed direction; expected duration_s too")
        rules.append(PushRule(
            when=when, to=to,
            force_n=_number(table, "force_n", where, 15.0, positive=True, maximum=MAX_HUMAN_FORCE_N),
            after_s=_number(table, "after_s", where, 0.5, minimum=0.0),
            duration_s=duration,
            ramp_s=_number(table, "ramp_s", where, 0.3, positive=True),
            direction=direction))
    return tuple(rules)


def _direction(table: Mapping[str, Any], where: str) -> tuple[float, float, float]:
    """The table's ``direction``: 3 finite numbers, not all zero, scaled to unit length (world)."""
    raw = table["direction"]
    if (not isinstance(raw, list) or len(raw) != 3
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in raw)):
        raise NudgebotError(f"{where}.direction: expected 3 numbers [x, y, z] (world), got {raw!r}")
    size = math.hypot(*raw)
    if size < 1e-9:
        raise NudgebotError(f"{where}.direction: expected a nonzero vector, got {raw!r}")
    return (raw[0] / size, raw[1] / size, raw[2] / size)


def _hand(raw: Any, scene: Scene) -> tuple[HandWaypoint, ...]:
    if not isinstance(raw, list):
        raise NudgebotError("human.hand: expected an array of tables [[human.hand]]")
    waypoints = []
    for i, table in enumerate(raw):
        where = f"human.hand[{i}]"
        if not isinstance(table, Mapping):
            raise NudgebotError(f"{where}: expected a table with at_s, toward")
        check_keys(table, {"at_s", "toward"}, where)
        waypoints.append(HandWaypoint(_number(table, "at_s", where, minimum=0.0),
                                      _object_name(table.get("toward"), f"{where}.toward", scene)))
    return tuple(sorted(waypoints, key=lambda w: w.at_s))


def _planner(raw: Any) -> PlannerSettings:
    if not isinstance(raw, Mapping):
        raise NudgebotError("planner: expected a table [planner]")
    from nudgebot.planner.backends import BACKEND_NAMES
    from nudgebot.planner.backends.options import check_file_options

    backend = raw.get("backend", "scripted")
    if not isinstance(backend, str) or backend not in BACKEND_NAMES:
        raise NudgebotError(f"planner.backend: expected one of {sorted(BACKEND_NAMES)}, got {backend!r}")
    replies = raw.get("replies", [])
    if not isinstance(replies, list) or not all(isinstance(r, str) for r in replies):
        raise NudgebotError("planner.replies: expected an array of strings like \"# Move ; on the counter &\"")
    for i, reply in enumerate(replies):
        if not reply.replace("\n", " ").replace("\t", " ").isprintable():
            raise NudgebotError(f"planner.replies[{i}]: expected printable text (line breaks and tabs aside), "
                                f"got {reply!r}")
    if backend == "scripted" and not replies:
        raise NudgebotError("planner.replies: the scripted backend needs at least one reply")
    memory = raw.get("memory", "hint")
    if not isinstance(memory, str) or memory not in MEMORY_MODES:
        raise NudgebotError(f"planner.memory: expected one of {list(MEMORY_MODES)}, got {memory!r}")
    options = check_file_options(backend, {k: v for k, v in raw.items() if k not in {"backend", "replies", "memory"}},
                                 "planner")
    return PlannerSettings(backend, tuple(replies), memory, options)


def _run(raw: Any) -> RunSettings:
    if not isinstance(raw, Mapping):
        raise NudgebotError("run: expected a table [run]")
    check_keys(raw, {"duration_s", "seed", "belief_hz", "particles"}, "run")
    seed = raw.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise NudgebotError(f"run.seed: expected an integer >= 0, got {seed!r}")
    particles = raw.get("particles", RunSettings.particles)
    if isinstance(particles, bool) or not isinstance(particles, int) or not 10 <= particles <= 100_000:
        raise NudgebotError(f"run.particles: expected an integer in 10…100000, got {particles!r}")
    return RunSettings(
        duration_s=_number(raw, "duration_s", "run", 30.0, positive=True, maximum=36_000),
        seed=seed,
        belief_hz=_number(raw, "belief_hz", "run", 100.0, minimum=1.0, maximum=1000.0),
        particles=particles)


def scenario_from_mapping(data: Mapping[str, Any], name: str = "scenario") -> Scenario:
    if not isinstance(data, Mapping):
        raise NudgebotError("scenario: expected a TOML table")
    check_keys(data, {"scene", "objects", "robot", "human", "planner", "run"}, "scenario")
    human = data.get("human", {})
    if not isinstance(human, Mapping):
        raise NudgebotError("human: expected a table [human]")
    check_keys(human, {"holding", "push", "hand"}, "human")
    robot = data.get("robot", {})
    gripper = False
    if isinstance(robot, Mapping):
        check_keys(robot, {"holding", "hand"}, "robot")
        gripper = robot.get("hand", False)
        if not isinstance(gripper, bool):
            raise NudgebotError(f"robot.hand: expected true (the arm has a hand that grasps) or false, got {gripper!r}")
        robot = {k: v for k, v in robot.items() if k != "hand"}
    tables = {k: v for k, v in data.items() if k in {"scene", "objects", "human"}}
    scene = scene_from_mapping({**tables, **({"robot": robot} if "robot" in data else {})}, where="scenario")
    ActionDictionary(scene)  # every attractor of the first state must be reachable
    planner = _planner(data.get("planner", {"backend": "local"}))
    pushes = _pushes(human.get("push", []), scene)
    if planner.backend == "scripted":
        _check_scripted_pushes(scene, planner.replies, pushes)
    return Scenario(
        scene=scene,
        planner=planner,
        pushes=pushes,
        hand=_hand(human.get("hand", []), scene),
        run=_run(data.get("run", {})),
        name=name,
        gripper=gripper)


def _check_scripted_pushes(scene: Scene, replies: tuple[str, ...], pushes: tuple[PushRule, ...]) -> None:
    """Follow the script, each valid reply assumed to succeed: a push toward the object the robot holds
    when the push's action starts would follow the hand itself and never end, so it is refused. The
    walk stops at the first push, since a correction changes what comes after."""
    from nudgebot.planner.parsing import parse_reply

    for j, reply in enumerate(replies):
        action = parse_reply(reply, valid_actions(scene)).action
        if action is None:
            continue  # rejected at run time; the state stays
        for i, rule in enumerate(pushes):
            if rule.when == action:
                if rule.duration_s is None and rule.to == scene.robot_holding:  # a bump ends by itself
                    raise NudgebotError(
                        f"human.push[{i}].to: {rule.to!r} is what the robot holds when it starts "
                        f"{action.text} (planner.replies[{j}]): a push toward its own held object never ends; "
                        "expected another object")
                return
        scene = scene_after(scene, action)


def builtin_scenarios() -> dict[str, Path]:
    """The scenario files shipped in the package, by name."""
    return packaged_toml_files("scenarios")


def load_builtin_scenario(name: str) -> Scenario:
    scenarios = builtin_scenarios()
    if name not in scenarios:
        raise NudgebotError(f"unknown built-in scenario {name!r}; expected one of {sorted(scenarios)}")
    return load_scenario(scenarios[name])


def resolve_scenario(text: str) -> Scenario:
    """A path to a scenario file, or the name of a built-in one."""
    if Path(text).suffix == ".toml" or Path(text).exists():
        return load_scenario(text)
    return load_builtin_scenario(text)


def load_scenario(path: str | Path) -> Scenario:
    """Load and validate a scenario file; every problem is a one-line NudgebotError."""
    return replace(load_toml_file(path, scenario_from_mapping, SCENARIO_FILE), source=shown(Path(path)))
