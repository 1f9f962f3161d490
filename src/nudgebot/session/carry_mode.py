"""Co-carry as the action executor runs it (:class:`~nudgebot.session.co_carry.CoCarry` is its
bookkeeping): entering and ending the mode with their events, the payload the arm carries, the watch for
the person letting go, and a lead told from a correction."""

from __future__ import annotations

import math

import numpy as np

from nudgebot.robot.base import Robot
from nudgebot.session.co_carry import CoCarry, CoCarryConfig
from nudgebot.session.contact import ForceBaseline
from nudgebot.session.events import EventLog
from nudgebot.task.world import World

__all__ = ["CarryMode"]


class CarryMode:
    """The mode in one session on ``robot`` in ``world``; ``baseline`` is the force estimate's tare (its
    bias is taken out of every force the mode reads). ``gain`` is the damping fraction the mode asks of
    the control law (1: not in it)."""

    def __init__(self, config: CoCarryConfig, robot: Robot, world: World, events: EventLog,
                 baseline: ForceBaseline) -> None:
        self.state = CoCarry(config)
        self.robot, self.world, self.events, self.baseline = robot, world, events, baseline
        self.gain = 1.0

    @property
    def active(self) -> bool:
        return self.state.active

    def enter(self, item: str, t: float) -> None:
        self.state.enter(item, self.world.scene[item].mass_kg, t)
        self.gain = self.state.config.gain_scale

    def action_started(self) -> None:
        """A new action runs: no lead seen in it yet."""
        self.state.action_started()

    def started(self, item: str, t: float) -> None:
        """``co-carry 'item'`` completed at time t (s): the person holds it too."""
        self.enter(item, t)
        self.events.emit("co_carry_started", t, item=item, mass_kg=self.state.mass_kg,
                         robot_share=self.state.config.robot_share)

    def end(self, t: float, reason: str) -> None:
        item = self.state.end()
        self.gain = 1.0
        self.sync_payload(t)
        self.events.emit("co_carry_ended", t, item=item, reason=reason,
                         robot_holding=self.world.robot_holding, human_holding=self.world.human_holding)

    def sync_payload(self, t: float = 0.0) -> None:
        """Tell the arm what its hand holds weighs (the held object's ``mass_kg``, 0 for nothing; in
        co-carry the robot's share of it)."""
        held = self.world.robot_holding
        if held is not None and held == self.state.item:
            self.robot.set_payload(self.state.payload_kg(t))
        else:
            self.robot.set_payload(self.world.scene[held].mass_kg if held is not None else 0.0)

    def let_go(self, t: float) -> bool:
        """At the belief rate in co-carry: the payload's handover, then the watch for the person letting go;
        True once they have (the robot then holds the item alone and the mode is over)."""
        if self.state.handing_over(t):
            self.sync_payload(t)
            return False
        estimate = self.robot.external_wrench_estimate()
        if estimate is None or not self.state.let_go(t, self.baseline.corrected(estimate)):
            return False
        self.world.let_go()
        self.end(t, "the person let go; the robot holds it alone, compliant")
        return True

    def leads_along(self, t: float, estimate: np.ndarray, hand_m: np.ndarray, running) -> bool:
        """Contact in co-carry (``estimate`` (6,) the arm's force estimate, the hand at ``hand_m`` (3,) m):
        whether it is the person leading toward the ``running`` action's attractor; the first such lead of
        an action is reported."""
        force = self.baseline.corrected(estimate)
        along, first = self.state.lead(force, hand_m, running.ds.position, self.baseline.on_n)
        if first:
            self.events.emit("co_carry_lead", t, action=running.executing, agrees=True,
                             force_n=round(math.hypot(*force.tolist()), 2))
        return along
