"""A :class:`nudgebot.session.session.Session` on a real arm, wired from a scenario.

The scenario's objects are poses in the robot's base frame (the setup's calibration,
docs/real-arms.md); the world is their bookkeeping (:class:`nudgebot.task.world.ObjectWorld`). There is
no physics and no simulated person: the arm's clock paces the loop and the real person's force reaches
the session through the arm's external-wrench estimate, so the scenario's ``[[human.*]]`` sections do
not apply.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Callable

import numpy as np

from nudgebot.errors import NudgebotError
from nudgebot.planner.planner import Planner
from nudgebot.robot.base import Robot
from nudgebot.scenario import Scenario
from nudgebot.session.build import scenario_config
from nudgebot.session.config import SessionConfig
from nudgebot.session.events import EventLog
from nudgebot.session.session import Session
from nudgebot.task.actions import Verb, attractor_pose
from nudgebot.task.reach_check import ARM_NAMES, check_scene_reach
from nudgebot.task.world import ObjectWorld, World

__all__ = ["build_real_session", "check_objects_reachable"]


def check_objects_reachable(scenario: Scenario, why_unreachable: Callable[[np.ndarray], str | None],
                            arm: str) -> None:
    """Every object allows ``arm`` each action its category allows (:mod:`nudgebot.task.reach_check`, for
    the iiwa and the FR3, whose chains nudgebot knows); for another arm, its "move over it" pose is one
    ``why_unreachable`` accepts. Else a NudgebotError naming the object."""
    if arm.lower() in ARM_NAMES:
        check_scene_reach(scenario.scene, arm.lower(), where=f"scenario {scenario.name!r}")
        return
    for obj in scenario.scene.objects:
        position, _ = attractor_pose(Verb.MOVE, obj.position)
        why = why_unreachable(position)
        if why is not None:
            raise NudgebotError(f"scenario object {obj.name!r} at {[round(float(v), 3) for v in obj.position]} "
                                f"is outside the {arm}'s reach: over it the hand would be {why}; expected objects "
                                f"the arm reaches (positions in the robot's base frame, m)")


def build_real_session(scenario: Scenario, robot: Robot, events: EventLog, planner: Planner,
                       reachable: Callable[[np.ndarray, np.ndarray], bool] | None = None,
                       config: SessionConfig | None = None, seed: int | None = None,
                       world: World | None = None) -> Session:
    """A session of ``scenario`` on ``robot`` (connected), in ``world`` (default: the scenario's objects
    as bookkeeping; :class:`nudgebot.real.hand_world.HandWorld` for an arm whose hand grasps). The
    planner is never paced by the session: the arm's clock is the wall clock already."""
    config = replace(scenario_config(scenario) if config is None else config, pace_planner=False)
    rng = np.random.default_rng(scenario.run.seed if seed is None else seed)
    world = ObjectWorld(scenario.scene) if world is None else world
    return Session(scenario, planner, events, config, rng, robot=robot, world=world, reachable=reachable)
