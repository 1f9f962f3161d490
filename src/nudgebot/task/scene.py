"""Scene: objects, their categories and positions, and who holds what.

Categories follow the paper's system prompt:

- ``A`` items with a mount: the robot can pick them up (containers);
- ``B`` environment places where a held item can be set down;
- ``C`` food without a mount, manipulated only atop a category-A item.

Positions are metres in the robot base frame (z up, the table top at z = 0).
A :class:`Scene` is an immutable snapshot; the simulator owns the changing one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from nudgebot.errors import NudgebotError
from nudgebot.files import load_toml, shown
from nudgebot.task.reach_check import check_scene_reach, loading_arm

CATEGORIES = ("A", "B", "C")
MAX_NAME_LENGTH = 80


@dataclass(frozen=True)
class SceneObject:
    """One perceived object. position: (3,) m, robot base frame; mass_kg: what it weighs in the hand (0:
    unknown or negligible), so the arm carries it and its weight is not read as a push."""

    name: str
    category: str
    position: tuple[float, float, float]
    heavy: bool = False
    mass_kg: float = 0.0

    def __post_init__(self) -> None:
        check_object_name(self.name)
        if self.category not in CATEGORIES:
            raise NudgebotError(f"object {self.name!r}: category expected one of A, B, C, got {self.category!r}")
        position = tuple(self.position) if isinstance(self.position, (list, tuple, np.ndarray)) else None
        if position is None or len(position) != 3 or not all(
            isinstance(v, (int, float, np.floating)) and not isinstance(v, bool) and math.isfinite(v)
            for v in position
        ):
            raise NudgebotError(
                f"object {self.name!r}: position expected [x, y, z] of 3 finite numbers (m), got {self.position!r}")
        object.__setattr__(self, "position", tuple(float(v) for v in position))
        if not isinstance(self.heavy, bool):
            raise NudgebotError(f"object {self.name!r}: heavy expected true or false, got {self.heavy!r}")
        if not (isinstance(self.mass_kg, (int, float)) and not isinstance(self.mass_kg, bool)
                and math.isfinite(self.mass_kg) and 0.0 <= self.mass_kg <= 20.0):
            raise NudgebotError(f"object {self.name!r}: mass_kg expected a number of kg in 0..20, got {self.mass_kg!r}")

    @property
    def position_array(self) -> np.ndarray:
        """(3,) m, base frame."""
        return np.array(self.position)


def check_object_name(name: object, what: str = "object name") -> None:
    """Raise unless ``name`` can name an object: a string of printable characters (no control
    characters, NUL or line breaks; the terminal, the prompt and the simulator show it), at most
    ``MAX_NAME_LENGTH`` long, without surrounding spaces or the reply's delimiters ``# ; & ' "``."""
    if not isinstance(name, str) or not name.strip():
        raise NudgebotError(f"{what}: expected a non-empty string, got {name!r}")
    if not name.isprintable():
        raise NudgebotError(f"{what}: expected printable characters only (no control characters), got {name!r}")
    if len(name) > MAX_NAME_LENGTH:
        raise NudgebotError(f"{what}: expected at most {MAX_NAME_LENGTH} characters, got {len(name)}: "
                            f"{name[:MAX_NAME_LENGTH]!r}…")
    if name != name.strip():
        raise NudgebotError(f"{what}: expected no spaces at its start or end, got {name!r}")
    if any(ch in name for ch in "#;&'\""):
        raise NudgebotError(f"object {name!r}: name must not contain any of # ; & ' \"")


@dataclass(frozen=True)
class Scene:
    """Objects plus holdings. ``robot_holding`` / ``human_holding`` name objects or are None; both naming
    the same heavy item is co-carry (the paper's mode for heavy items: they carry it together)."""

    objects: tuple[SceneObject, ...]
    robot_holding: str | None = None
    human_holding: str | None = None
    _index: dict = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        objects = tuple(self.objects)
        object.__setattr__(self, "objects", objects)
        index: dict[str, SceneObject] = {}
        for obj in objects:
            if not isinstance(obj, SceneObject):
                raise NudgebotError(f"scene objects: expected SceneObject, got {type(obj).__name__}")
            if obj.name in index:
                raise NudgebotError(f"scene objects: duplicate name {obj.name!r}")
            index[obj.name] = obj
        object.__setattr__(self, "_index", index)
        for who in ("robot_holding", "human_holding"):
            held = getattr(self, who)
            if held is None:
                continue
            if held not in index:
                raise NudgebotError(f"{who}: unknown object {held!r}; expected one of {sorted(index)}")
            if index[held].category != "A":
                raise NudgebotError(f"{who}: {held!r} is category {index[held].category}; only category-A items can be held")
        if self.robot_holding is not None and self.robot_holding == self.human_holding \
                and not index[self.robot_holding].heavy:
            raise NudgebotError(f"robot and human cannot both hold {self.robot_holding!r}: only a heavy item is "
                                "carried together (co-carry)")

    @property
    def co_carried(self) -> str | None:
        """The heavy item the robot and the person carry together (co-carry), or None."""
        held = self.robot_holding
        return held if held is not None and held == self.human_holding else None

    def __getitem__(self, name: str) -> SceneObject:
        try:
            return self._index[name]
        except KeyError:
            raise NudgebotError(f"unknown object {name!r}; expected one of {sorted(self._index)}") from None

    def __contains__(self, name: object) -> bool:
        return name in self._index

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(obj.name for obj in self.objects)

    def of_category(self, category: str) -> tuple[SceneObject, ...]:
        return tuple(obj for obj in self.objects if obj.category == category)

    def with_holdings(self, robot: str | None | type(...) = ..., human: str | None | type(...) = ...) -> "Scene":
        """Copy with new holdings (``...`` keeps the current value)."""
        return replace(self,
                       robot_holding=self.robot_holding if robot is ... else robot,
                       human_holding=self.human_holding if human is ... else human)

    def with_position(self, name: str, position) -> "Scene":
        """Copy with one object moved to ``position`` (3,) m."""
        moved = replace(self[name], position=tuple(float(v) for v in position))
        return replace(self, objects=tuple(moved if o.name == name else o for o in self.objects))


def kitchen() -> Scene:
    """The paper's kitchen on a counter in front of the iiwa (base at the origin, facing +x): the sink
    and the gallon on its right, the stove and the beans on its left, the counter, the board and the
    rest of the food between, all where the arm can do every action their categories allow
    (docs/scenarios.md)."""
    return Scene(objects=(
        SceneObject("gallon of water", "A", (0.50, -0.42, 0.0)),
        SceneObject("cooking pot", "A", (0.66, 0.10, 0.0)),
        SceneObject("cutting board", "A", (0.52, -0.08, 0.0)),
        SceneObject("on the stove", "B", (0.52, 0.42, 0.0)),
        SceneObject("in the sink", "B", (0.30, -0.58, 0.0)),
        SceneObject("on the counter", "B", (0.64, -0.26, 0.0)),
        SceneObject("lettuce", "C", (0.56, -0.18, 0.0)),
        SceneObject("chicken breast", "C", (0.50, 0.06, 0.0)),
        SceneObject("beans", "C", (0.30, 0.50, 0.0)),
    ))


BUILT_IN_SCENES = {"kitchen": kitchen}


def scene_from_mapping(data: Mapping[str, Any], where: str = "scene", arm: str | None = "") -> Scene:
    """Build a scene from parsed TOML: ``scene = "kitchen"`` and/or ``[[objects]]``, ``[robot] holding``,
    ``[human] holding``. Objects given explicitly replace built-in ones of the same name. Each object
    must allow ``arm`` every action its category allows (:mod:`nudgebot.task.reach_check`; "": the arm
    of :func:`~nudgebot.task.reach_check.loading_for`, the iiwa by default; None: no check)."""
    if not isinstance(data, Mapping):
        raise NudgebotError(f"{where}: expected a table, got {type(data).__name__}")
    objects: dict[str, SceneObject] = {}
    fields: dict[str, str] = {}
    base = data.get("scene")
    if base is not None:
        if not isinstance(base, str) or base not in BUILT_IN_SCENES:
            raise NudgebotError(f"{where}: scene expected one of {sorted(BUILT_IN_SCENES)}, got {base!r}")
        objects = {o.name: o for o in BUILT_IN_SCENES[base]().objects}
        fields = {name: f"scene = {base!r}" for name in objects}
    raw_objects = data.get("objects", [])
    if not isinstance(raw_objects, list):
        raise NudgebotError(f"{where}: objects expected an array of tables [[objects]], got {type(raw_objects).__name__}")
    given: dict[str, int] = {}  # name: index of its [[objects]] entry
    for i, raw in enumerate(raw_objects):
        field_where = f"{where}: objects[{i}]"
        if not isinstance(raw, Mapping):
            raise NudgebotError(f"{field_where}: expected a table with name, category, position")
        unknown = set(raw) - {"name", "category", "position", "heavy", "mass_kg"}
        if unknown:
            raise NudgebotError(f"{field_where}: unknown field(s) {sorted(unknown)}; expected name, category, position, "
                                f"heavy, mass_kg")
        for key in ("name", "category", "position"):
            if key not in raw:
                raise NudgebotError(f"{field_where}: missing field {key!r}")
        try:
            obj = SceneObject(raw["name"], raw["category"], raw["position"], raw.get("heavy", False),
                              raw.get("mass_kg", 0.0))
        except NudgebotError as error:
            raise NudgebotError(f"{field_where}: {error}") from None
        if obj.name in given:
            raise NudgebotError(f"{field_where}.name: {obj.name!r} is objects[{given[obj.name]}]'s name too; "
                                "expected unique names")
        given[obj.name] = i
        objects[obj.name] = obj
        fields[obj.name] = f"objects[{i}].position"
    if not objects:
        raise NudgebotError(f"{where}: expected scene = \"kitchen\" or at least one [[objects]] entry")
    holdings = {}
    for who in ("robot", "human"):
        table = data.get(who, {})
        if not isinstance(table, Mapping):
            raise NudgebotError(f"{where}: [{who}] expected a table")
        held = table.get("holding")
        if held is not None and not isinstance(held, str):
            raise NudgebotError(f"{where}: {who}.holding expected an object name, got {held!r}")
        holdings[who] = held
    try:
        scene = Scene(tuple(objects.values()), holdings["robot"], holdings["human"])
    except NudgebotError as error:
        raise NudgebotError(f"{where}: {error}") from None
    if arm is None:
        return scene
    return check_scene_reach(scene, arm or loading_arm(), where, fields)


def packaged_toml_files(folder: str) -> dict[str, Path]:
    """The ``.toml`` files in the package folder ``nudgebot/<folder>``, by stem (built-in scenarios, tasks)."""
    import importlib.resources

    entries = (importlib.resources.files("nudgebot") / folder).iterdir()
    return {Path(str(entry)).stem: Path(str(entry)) for entry in entries if str(entry).endswith(".toml")}


SCENE_FILE = 'a TOML scene file: scene = "kitchen" and/or [[objects]] tables (docs/scenarios.md)'


def load_scene(path: str | Path) -> Scene:
    """Load a scene from a TOML file (see docs/scenarios.md)."""
    return scene_from_mapping(load_toml(path, SCENE_FILE), where=shown(Path(path)))
