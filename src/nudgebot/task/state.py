"""What the planner is told (:class:`PlannerState`): the state now, and the state a running action is
expected to end in.

The session asks the planner for a decision when an action ends. Most actions end
the way they were planned, so while the robot executes one, the planner can
prepare the prompt of the state it will then be in (:meth:`Planner.prefetch`):
the action succeeded (corrected or not), the arm rests at its attractor, holdings
changed as the action implies, and the person still approaches what they approach
now. The prediction only saves time: the decision is made for the real state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from nudgebot.ds import DSAction
from nudgebot.errors import NudgebotError
from nudgebot.geometry import pose_error_norms, quat_angle
from nudgebot.task.actions import ActionDictionary, SemanticAction, Verb, holding_after, valid_actions
from nudgebot.task.scene import Scene

OUTCOMES = ("succeeded", "failed")
# A container stands at a place when it is this close to the place's position, horizontally (m): a
# place action puts it exactly there, and the kitchen's places are tens of centimetres apart.
PLACED_WITHIN_M = 0.05


def _check_name(value: Any, what: str) -> None:
    if value is not None and (not isinstance(value, str) or not value.strip()):
        raise NudgebotError(f"PlannerState.{what}: expected an object name or None, got {value!r}")


def _check_placements(value: Any) -> tuple[tuple[str, str | None], ...]:
    """``value`` as (container, place or None) pairs sorted by container, or a NudgebotError."""
    pairs = tuple(value.items()) if isinstance(value, Mapping) else value
    if isinstance(pairs, (str, bytes)) or not hasattr(pairs, "__iter__"):
        raise NudgebotError(f"PlannerState.placements: expected (object, place or None) pairs, got {value!r}")
    checked = []
    for pair in pairs:
        if not isinstance(pair, (tuple, list)) or len(pair) != 2 or not isinstance(pair[0], str) or not pair[0] \
                or not (pair[1] is None or (isinstance(pair[1], str) and pair[1])):
            raise NudgebotError(f"PlannerState.placements: expected (object, place or None) pairs, got {pair!r}")
        checked.append((pair[0], pair[1]))
    if len({name for name, _ in checked}) != len(checked):
        raise NudgebotError("PlannerState.placements: expected each object once, got duplicates")
    return tuple(sorted(checked))


def placements_of(scene: Scene) -> tuple[tuple[str, str | None], ...]:
    """Where each container nobody holds stands: (its name, the place it is at or None where no place
    is within :data:`PLACED_WITHIN_M`), sorted by name. Only containers move (pick and place)."""
    places = scene.of_category("B")
    pairs = []
    for obj in scene.of_category("A"):
        if obj.name in (scene.robot_holding, scene.human_holding):
            continue
        at = None
        for place in places:
            if math.dist(obj.position[:2], place.position[:2]) < PLACED_WITHIN_M:
                at = place.name
                break
        pairs.append((obj.name, at))
    return tuple(sorted(pairs))


def _check_action(value: Any, what: str) -> None:
    if value is not None and not isinstance(value, SemanticAction):
        raise NudgebotError(f"PlannerState.{what}: expected a SemanticAction or None, got {type(value).__name__}")


@dataclass(frozen=True)
class PlannerState:
    """What the planner is told at one query (the paper's semantic scene description).

    robot_holding / human_holding: held object names, None = nothing.
    robot_approaching: the target of the robot's planned action; human_approaching:
        the object the hand-intent filter says the person is moving towards.
    last_action / last_outcome: the action whose outcome is reported ("succeeded" /
        "failed"; None = not reported). After a correction that is the executed one.
    correction: the action the person pushed the robot to in the previous step, or None.
    executed: the final action the robot executed in the previous step (shown with a correction).
    valid_actions: every action the robot may choose now, in prompt order.
    placements: where each container nobody holds stands, (name, place or None) sorted by name
        (:func:`placements_of`); () = not known. Not in the prompt: it tells situations apart in memory.
    """

    robot_holding: str | None = None
    human_holding: str | None = None
    robot_approaching: str | None = None
    human_approaching: str | None = None
    last_action: SemanticAction | None = None
    last_outcome: str | None = None
    correction: SemanticAction | None = None
    executed: SemanticAction | None = None
    valid_actions: tuple[SemanticAction, ...] = field(default=())
    placements: tuple[tuple[str, str | None], ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "placements", _check_placements(self.placements))
        for name in ("robot_holding", "human_holding", "robot_approaching", "human_approaching"):
            _check_name(getattr(self, name), name)
        for name in ("last_action", "correction", "executed"):
            _check_action(getattr(self, name), name)
        if self.last_outcome not in (None, *OUTCOMES):
            raise NudgebotError(f"PlannerState.last_outcome: expected one of succeeded, failed or None, "
                                f"got {self.last_outcome!r}")
        if self.last_outcome is not None and self.last_action is None:
            raise NudgebotError("PlannerState.last_outcome: an outcome needs the last_action it belongs to")
        if isinstance(self.valid_actions, (str, bytes)) or not hasattr(self.valid_actions, "__iter__"):
            raise NudgebotError(f"PlannerState.valid_actions: expected a sequence of SemanticAction, "
                                f"got {type(self.valid_actions).__name__}")
        actions = tuple(self.valid_actions)
        for action in actions:
            if not isinstance(action, SemanticAction):
                raise NudgebotError(f"PlannerState.valid_actions: expected SemanticAction items, "
                                    f"got {type(action).__name__}")
        if len(set(actions)) != len(actions):
            raise NudgebotError("PlannerState.valid_actions: expected each action once, got duplicates")
        object.__setattr__(self, "valid_actions", actions)

    @classmethod
    def from_scene(cls, scene: Scene, **fields: Any) -> "PlannerState":
        """Holdings and valid actions from ``scene``; every other field by keyword."""
        for name in ("robot_holding", "human_holding", "valid_actions", "placements"):
            if name in fields:
                raise NudgebotError(f"PlannerState.from_scene: {name} comes from the scene; do not pass it")
        return cls(robot_holding=scene.robot_holding, human_holding=scene.human_holding,
                   valid_actions=tuple(valid_actions(scene)), placements=placements_of(scene), **fields)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (actions in the prompt form ``place 'on the stove'``)."""
        def text(action: SemanticAction | None) -> str | None:
            return None if action is None else action.text
        return {
            "robot_holding": self.robot_holding, "human_holding": self.human_holding,
            "robot_approaching": self.robot_approaching, "human_approaching": self.human_approaching,
            "last_action": text(self.last_action), "last_outcome": self.last_outcome,
            "correction": text(self.correction), "executed": text(self.executed),
            "valid_actions": [a.text for a in self.valid_actions],
            "placements": dict(self.placements),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "PlannerState":
        """Inverse of :meth:`to_dict`; raises NudgebotError on malformed input."""
        if not isinstance(data, Mapping):
            raise NudgebotError(f"PlannerState: expected a mapping, got {type(data).__name__}")

        def action(value: Any) -> SemanticAction | None:
            if value is None:
                return None
            if not isinstance(value, str):
                raise NudgebotError(f"PlannerState: expected an action like \"place 'on the stove'\", got {value!r}")
            return SemanticAction.parse_text(value)

        raw_valid = data.get("valid_actions", [])
        if not isinstance(raw_valid, list):
            raise NudgebotError("PlannerState.valid_actions: expected a list of actions")
        return cls(robot_holding=data.get("robot_holding"), human_holding=data.get("human_holding"),
                   robot_approaching=data.get("robot_approaching"), human_approaching=data.get("human_approaching"),
                   last_action=action(data.get("last_action")), last_outcome=data.get("last_outcome"),
                   correction=action(data.get("correction")), executed=action(data.get("executed")),
                   valid_actions=tuple(action(a) for a in raw_valid), placements=data.get("placements", ()))


# ---------------------------------------------------------------- system prompt


def at_attractor(position: np.ndarray, orientation: np.ndarray, ee_position: np.ndarray, ee_quat: np.ndarray,
                 position_m: float, angle_rad: float) -> np.ndarray:
    """Whether the pose ``ee_position`` (3,) m, ``ee_quat`` (4,) wxyz is within ``position_m`` and
    ``angle_rad`` of attractor(s) ``position`` (..., 3), ``orientation`` (..., 4), world: (...) bool."""
    return ((np.linalg.norm(position - ee_position, axis=-1) < position_m)
            & (quat_angle(orientation, ee_quat) < angle_rad))


def at_attractor_one(position: np.ndarray, orientation: np.ndarray, ee_position: np.ndarray, ee_quat: np.ndarray,
                     position_m: float, angle_rad: float) -> bool:
    """:func:`at_attractor` for one attractor, position (3,) m and orientation (4,) unit wxyz, in scalar
    arithmetic (:func:`nudgebot.geometry.pose_error_norms`)."""
    distance_m, angle = pose_error_norms(position, orientation, ee_position, ee_quat)
    return distance_m < position_m and angle < angle_rad


def useful_actions(dictionary: ActionDictionary, ee_position: np.ndarray, ee_quat: np.ndarray,
                   position_m: float, angle_rad: float) -> tuple[SemanticAction, ...]:
    """The valid actions minus those whose attractor the arm already holds (:func:`at_attractor`):
    such an action would complete at once and do nothing (a small model likes to repeat its last reply)."""
    arrays = dictionary.arrays
    done = at_attractor(arrays.position, arrays.orientation, ee_position, ee_quat, position_m, angle_rad)
    kept = tuple(a for a, at in zip(dictionary.semantic, done) if not at)
    return kept or tuple(dictionary.semantic)


def planner_state(scene: Scene, last: dict, human_approaching: str | None, dictionary: ActionDictionary,
                  ee_position: np.ndarray, ee_quat: np.ndarray, position_m: float, angle_rad: float) -> PlannerState:
    """The state of a planner query in ``scene`` after the step ``last`` ({"action", "outcome",
    "executed", "correction"}), the arm at ``ee_position``, ``ee_quat`` (tolerances as :func:`useful_actions`)."""
    executed = last["executed"]
    return PlannerState(
        robot_holding=scene.robot_holding, human_holding=scene.human_holding,
        robot_approaching=executed.item if executed is not None else None, human_approaching=human_approaching,
        last_action=last["action"], last_outcome=last["outcome"], correction=last["correction"],
        executed=executed if last["correction"] else None,
        valid_actions=useful_actions(dictionary, ee_position, ee_quat, position_m, angle_rad),
        placements=placements_of(scene))


def scene_after(scene: Scene, action: SemanticAction) -> Scene:
    """``scene`` once ``action`` has succeeded: the new holdings, and a placed object standing where
    it was put (as the kitchen world leaves it)."""
    held = scene.robot_holding
    after = scene.with_holdings(robot=holding_after(action, held))
    if action.verb is Verb.CO_CARRY:  # the mode: the person takes hold of the item too
        after = after.with_holdings(human=held)
    elif action.verb is Verb.PLACE and scene.co_carried is not None:  # placing it ends the mode
        after = after.with_holdings(human=None)
    if action.verb is Verb.PLACE and held is not None:
        after = after.with_position(held, scene[action.item].position)
    return after


def expected_state(scene: Scene, action: SemanticAction, corrected: bool, attractor: DSAction,
                   human_approaching: str | None, position_m: float, angle_rad: float,
                   reachable=None) -> PlannerState:
    """The planner state after ``action`` (executing now in ``scene``, its DS ``attractor``) succeeds;
    ``corrected``: the person corrected the robot to it. Tolerances as :func:`useful_actions`;
    ``reachable`` as :class:`~nudgebot.task.actions.ActionDictionary` takes it."""
    after = scene_after(scene, action)
    last = {"action": action, "outcome": "succeeded", "executed": action, "correction": action if corrected else None}
    return planner_state(after, last, human_approaching, ActionDictionary(after, reachable=reachable), attractor.position,
                         attractor.orientation, position_m, angle_rad)
