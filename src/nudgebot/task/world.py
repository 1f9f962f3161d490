"""The world the session acts in: where each object stands and who holds what.

:class:`World` is what the session needs of it. :class:`ObjectWorld` is the plain
bookkeeping: objects stand where the scene puts them, a picked object follows the
hand, a placed one stands at its place. A real setup uses it as it is (the
scenario's poses are the calibration); the simulated kitchen adds its visual
markers on top (:class:`nudgebot.sim.kitchen.KitchenWorld`).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from nudgebot.errors import NudgebotError
from nudgebot.task.actions import ActionGeometry, SemanticAction, Verb
from nudgebot.task.scene import Scene


class World(Protocol):
    """Object positions (name -> (3,) m, world) and holdings, as the session sees them."""

    geometry: ActionGeometry
    positions: dict[str, np.ndarray]
    robot_holding: str | None
    human_holding: str | None

    @property
    def scene(self) -> Scene:
        """An immutable snapshot of the current positions and holdings."""

    def follow_hand(self, ee_position: np.ndarray) -> None:
        """Move the held object with the end effector ((3,) m, world)."""

    def apply_effect(self, action: SemanticAction, ee_position: np.ndarray) -> str | None:
        """The effect of a completed action: "attached" (pick), "released" (place), "co-carry" (the
        person takes hold of the held heavy item too) or None."""

    def let_go(self) -> str | None:
        """The person lets go of the item they carry with the robot; returns it (None: they carried nothing)."""


class ObjectWorld:
    """Objects and holdings as bookkeeping: a pick attaches, a place releases at the place's position."""

    def __init__(self, scene: Scene, geometry: ActionGeometry = ActionGeometry()) -> None:
        self.geometry = geometry
        self._scene = scene
        self.positions = {o.name: np.array(o.position, dtype=float) for o in scene.objects}  # name -> (3,) m world
        self.robot_holding = scene.robot_holding
        self.human_holding = scene.human_holding
        self._held_offset = np.array([0.0, 0.0, -geometry.pick_height_m])  # (3,) m world: a held object from the EE
        self._held_offset.setflags(write=False)

    @property
    def scene(self) -> Scene:
        """An immutable snapshot of the current positions and holdings."""
        scene = self._scene.with_holdings(robot=None, human=None)
        for name, position in self.positions.items():
            # a held object is wherever the hand is; the snapshot keeps where it last stood
            if name != self.robot_holding and tuple(position) != scene[name].position:
                scene = scene.with_position(name, position)
        self._scene = scene
        return scene.with_holdings(robot=self.robot_holding, human=self.human_holding)

    def follow_hand(self, ee_position: np.ndarray) -> None:
        """Move the held object with the end effector (call at any rate)."""
        name = self.robot_holding
        if name is not None:
            self.positions[name] = ee_position + self._held_offset
            self.moved(name)

    def apply_effect(self, action: SemanticAction, ee_position: np.ndarray) -> str | None:
        """Attach on pick, release on place (ending a co-carry), the person's hold on co-carry; returns
        "attached"/"released"/"co-carry"/None."""
        if action.verb is Verb.PICK:
            if self.robot_holding is not None:
                raise NudgebotError(f"cannot pick {action.item!r}: already holding {self.robot_holding!r}")
            self.robot_holding = action.item
            self.follow_hand(ee_position)
            return "attached"
        if action.verb is Verb.PLACE:
            if self.robot_holding is None:
                raise NudgebotError(f"cannot place at {action.item!r}: holding nothing")
            item = self.robot_holding
            self.positions[item] = self.positions[action.item].copy()
            if self.human_holding == item:  # placed together: the co-carry is over
                self.human_holding = None
            self.robot_holding = None
            self.moved(item)
            return "released"
        if action.verb is Verb.CO_CARRY:
            if self.robot_holding != action.item:
                raise NudgebotError(f"cannot co-carry {action.item!r}: the robot holds {self.robot_holding!r}")
            self.human_holding = action.item
            return "co-carry"
        return None

    def let_go(self) -> str | None:
        """The person lets go of the item they carry with the robot, which the robot then holds alone."""
        item = self.human_holding
        if item is None or item != self.robot_holding:
            return None
        self.human_holding = None
        return item

    def moved(self, name: str) -> None:
        """Called after object ``name`` moved; a world that shows its objects redraws it here."""
