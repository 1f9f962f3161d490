"""What the planner is asked: the state now, and the state a running action is expected to end in.

The session asks the planner for a decision when an action ends. Most actions end
the way they were planned, so while the robot executes one, the planner can
prepare the prompt of the state it will then be in (:meth:`Planner.prefetch`):
the action succeeded (corrected or not), the arm rests at its attractor, holdings
changed as the action implies, and the person still approaches what they approach
now. The prediction only saves time: the decision is made for the real state.
"""

from __future__ import annotations

import numpy as np

from nudgebot.actions import ActionDictionary, SemanticAction, Verb, holding_after
from nudgebot.ds import DSAction
from nudgebot.geometry import pose_error_norms, quat_angle
from nudgebot.planner.prompts import PlannerState
from nudgebot.scene import Scene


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
        valid_actions=useful_actions(dictionary, ee_position, ee_quat, position_m, angle_rad))


def scene_after(scene: Scene, action: SemanticAction) -> Scene:
    """``scene`` once ``action`` has succeeded: the new holdings, and a placed object standing where
    it was put (as the kitchen world leaves it)."""
    held = scene.robot_holding
    after = scene.with_holdings(robot=holding_after(action, held))
    if action.verb is Verb.PLACE and held is not None:
        after = after.with_position(held, scene[action.item].position)
    return after


def expected_state(scene: Scene, action: SemanticAction, corrected: bool, attractor: DSAction,
                   human_approaching: str | None, position_m: float, angle_rad: float,
                   reachable=None) -> PlannerState:
    """The planner state after ``action`` (executing now in ``scene``, its DS ``attractor``) succeeds;
    ``corrected``: the person corrected the robot to it. Tolerances as :func:`useful_actions`;
    ``reachable`` as :class:`~nudgebot.actions.ActionDictionary` takes it."""
    after = scene_after(scene, action)
    last = {"action": action, "outcome": "succeeded", "executed": action, "correction": action if corrected else None}
    return planner_state(after, last, human_approaching, ActionDictionary(after, reachable=reachable), attractor.position,
                         attractor.orientation, position_m, angle_rad)
