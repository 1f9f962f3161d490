"""A :class:`nudgebot.session.session.Session` in the simulated kitchen, wired from a scenario: the
kitchen world and its iiwa (robot and physics), the simulated person, the planner backend, memory
mode and seed."""

from __future__ import annotations

import numpy as np

from nudgebot.errors import NudgebotError
from nudgebot.planner.planner import Planner
from nudgebot.robot.reach import reachable
from nudgebot.robot.route import route_planner
from nudgebot.scenario import Scenario
from nudgebot.session.build import scenario_config, scenario_planner
from nudgebot.session.config import SessionConfig
from nudgebot.session.events import EventLog
from nudgebot.session.session import Session
from nudgebot.sim.co_carry_person import CoCarryPerson
from nudgebot.sim.harness import SimHarness
from nudgebot.sim.human import HumanConfig, SimulatedHuman
from nudgebot.sim.kitchen import KitchenWorld
from nudgebot.sim.push_aims import check_push_aims

__all__ = ["build_session"]


def build_session(scenario: Scenario, events: EventLog, config: SessionConfig | None = None, seed: int | None = None,
                  backend_name: str | None = None, memory_mode: str | None = None, history=None,
                  repeat_last: bool = False, backend=None, planner: Planner | None = None,
                  human: SimulatedHuman | None = None, human_config: HumanConfig = HumanConfig(),
                  force_estimate: str = "observer") -> Session:
    """A simulated session: its planner backend (or ``backend_name``), memory mode and seed; the person
    is ``human``, or one following the scenario's pushes and hand waypoints with ``human_config``, who
    in co-carry holds the item too (:class:`~nudgebot.sim.co_carry_person.CoCarryPerson`, unless it is one);
    ``force_estimate`` is the simulated arm's (nudgebot.robot.iiwa.arm: "observer" or "exact").
    Without ``config`` the scenario's belief rate and particle count apply."""
    if human is None:  # before the planner: a bad push is the file's fault, found before a model loads
        try:
            check_push_aims(scenario.pushes, scenario.scene)
        except NudgebotError as error:
            raise NudgebotError(f"{scenario.source}: {error}" if scenario.source else str(error)) from None
        human = SimulatedHuman(scenario.pushes, scenario.hand, human_config)
    if not isinstance(human, CoCarryPerson):  # whoever it is also carries heavy items with the robot
        human = CoCarryPerson(human, {o.name: o.mass_kg for o in scenario.scene.objects},
                              holding=scenario.scene.co_carried)
    if config is None:
        config = scenario_config(scenario)
    if planner is None:
        planner = scenario_planner(scenario, backend_name, memory_mode, history, repeat_last, backend)
    rng = np.random.default_rng(scenario.run.seed if seed is None else seed)
    world = KitchenWorld(scenario.scene, force_estimate=force_estimate)
    return Session(scenario, planner, events, config, rng, robot=world.robot, world=world,
                   harness=SimHarness(world.robot, human), reachable=reachable if config.reach_check else None,
                   route=route_planner("iiwa") if config.route else None)
