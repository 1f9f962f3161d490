"""Where each action puts the hand: the verbs, the heights above an object, the hand's orientation.

Pure geometry, below the scene (which checks its objects' attractors against the arm's reach,
:mod:`nudgebot.task.reach_check`) and the action dictionary (:mod:`nudgebot.task.actions`, which
re-exports these names).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from nudgebot.errors import NudgebotError
from nudgebot.geometry import quat_from_axis_angle, quat_multiply

__all__ = ["DOWN_QUAT", "ActionGeometry", "Verb", "attractor_pose"]


class Verb(enum.Enum):
    PICK = "pick"
    PLACE = "place"
    MOVE = "move"
    TILT = "tilt"
    UNTILT = "untilt"
    CO_CARRY = "co-carry"

    @property
    def title(self) -> str:
        """The capitalised form used in replies: ``Pick``, ``Co-carry``."""
        return self.value.capitalize()

    @classmethod
    def parse(cls, text: str) -> "Verb":
        key = text.strip().lower().replace("_", "-").replace(" ", "-")
        for verb in cls:
            if verb.value == key or verb.value.replace("-", "") == key.replace("-", ""):
                return verb
        raise NudgebotError(f"unknown action {text!r}; expected one of {[v.value for v in cls]}")


@dataclass(frozen=True)
class ActionGeometry:
    """Where each kind of action puts the end effector, relative to its object.

    Heights are metres above the object's position; the tool points straight
    down (world −z) except when tilted, by ``tilt_deg`` about world +x.
    """

    move_height_m: float = 0.25
    pick_height_m: float = 0.12
    place_height_m: float = 0.15
    pour_height_m: float = 0.20
    tilt_deg: float = 20.0

    def __post_init__(self) -> None:
        heights = [self.move_height_m, self.pick_height_m, self.place_height_m, self.pour_height_m]
        if len(set(heights)) < len(heights):
            # distinct heights keep every dictionary attractor distinct: DS -> semantic is exact
            raise NudgebotError(f"ActionGeometry: expected four different heights, got {heights}")
        for name in ("move_height_m", "pick_height_m", "place_height_m", "pour_height_m"):
            value = getattr(self, name)
            if not (0.0 < value < 0.5):
                raise NudgebotError(f"ActionGeometry.{name}: expected 0 < value < 0.5 m, got {value}")
        if not (0.0 < self.tilt_deg <= 90.0):
            raise NudgebotError(f"ActionGeometry.tilt_deg: expected 0 < value <= 90, got {self.tilt_deg}")


# Tool pointing down (world −z): a rotation of π about world y, the iiwa's home orientation.
DOWN_QUAT = np.array([0.0, 0.0, 1.0, 0.0])  # (4,) wxyz, world


def attractor_pose(verb: Verb, object_position, geometry: ActionGeometry = ActionGeometry()
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Where ``verb`` on an object at ``object_position`` (3,) m puts the hand: position (3,) m and
    orientation (4,) wxyz, world (no reachability check)."""
    position = np.array(object_position, dtype=float)
    orientation = DOWN_QUAT
    height = {Verb.PICK: geometry.pick_height_m, Verb.PLACE: geometry.place_height_m,
              Verb.TILT: geometry.pour_height_m, Verb.UNTILT: geometry.pour_height_m}.get(
        verb, geometry.move_height_m)
    position[2] += height
    if verb is Verb.TILT:
        orientation = quat_multiply(quat_from_axis_angle(np.array([1.0, 0.0, 0.0]), np.radians(geometry.tilt_deg)),
                                    DOWN_QUAT)
    return position, orientation
