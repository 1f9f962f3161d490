"""The simulated person in co-carry: holds the heavy item with the robot and walks it toward their goal.

:class:`CoCarryPerson` wraps any simulated person (a scenario's pushes, a task's person) and adds
their grip on the item from the moment ``co-carry`` completes until the item is placed or they let go:

- *the lift*: they keep the item from sinking below the height they want it at. Their vertical force
  follows the vertical velocity they fall short of, proportionally and by its integral (``lift_*``),
  so what they end up lifting is whatever part of the weight the robot leaves them: measured by
  the simulation, not assumed (:meth:`CoCarryPerson.effort`);
- *the lead*: while an action runs and the wrapped person is not pushing, they guide the item toward
  their goal as a push does (a comfortable speed, slowing near it, a bounded force); without a goal
  they go along with the robot's own motion. A push of the wrapped person is their lead otherwise;
- *letting go*: ``let_go_after_s`` after the first action of the carry starts, their lift and lead
  fade out over ``release_s`` and they hold nothing any more.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np

from nudgebot._checks import positive_fields
from nudgebot.errors import NudgebotError
from nudgebot.geometry import bounded3, norm3
from nudgebot.scenario import PushRule
from nudgebot.session.interfaces import Person
from nudgebot.task.actions import SemanticAction, Verb

__all__ = ["CoCarryPerson", "CoCarryPersonConfig", "toward"]

GRAVITY_M_S2 = 9.81

# goal(action, aim_of) -> the pose the person walks the item to while ``action`` runs: position (3,) m
# world and orientation (4,) or None; None: no goal of their own (they go along)
Goal = Callable[[SemanticAction, Callable], "tuple[np.ndarray, np.ndarray | None] | None"]


@dataclass(frozen=True)
class CoCarryPersonConfig:
    """lift_gain_n_s_m, lift_integral_n_m: the lift's force per m/s of vertical shortfall and its
    integral's (N per m); guide_speed_m_s, approach_rate_per_s, lead_gain_n_s_m, lead_force_n: the lead
    (as a push's guide law: speed, slowing per metre left, force per m/s of shortfall, its bound);
    arrived_m: within this distance (m) of their goal they are there: they lead no more and go along with
    the robot (a person does not tug at a pot a centimetre short of where they want it);
    let_go_after_s: they let go this long (s) after the first action of the carry starts (None: never);
    release_s: their grip fades over this long (s)."""

    lift_gain_n_s_m: float = 150.0
    lift_integral_n_m: float = 3000.0
    guide_speed_m_s: float = 0.2
    approach_rate_per_s: float = 0.5
    lead_gain_n_s_m: float = 120.0
    lead_force_n: float = 10.0
    arrived_m: float = 0.02
    let_go_after_s: float | None = None
    release_s: float = 0.1

    def __post_init__(self) -> None:
        positive_fields(self, "lift_gain_n_s_m", "lift_integral_n_m", "guide_speed_m_s", "approach_rate_per_s",
                        "lead_gain_n_s_m", "lead_force_n", "arrived_m", "release_s")
        if self.let_go_after_s is not None and not (isinstance(self.let_go_after_s, (int, float))
                                                    and self.let_go_after_s >= 0.0):
            raise NudgebotError(f"CoCarryPersonConfig.let_go_after_s: expected None or a time >= 0 s, "
                                f"got {self.let_go_after_s!r}")


def toward(name: str) -> Goal:
    """A goal: the running action's verb on ``name`` if that is valid, else over it (as a push aims)."""
    def goal(action: SemanticAction, aim_of) -> tuple[np.ndarray, np.ndarray | None]:
        return aim_of(PushRule(when=action, to=name))
    return goal


class CoCarryPerson:
    """``inner`` (a :class:`~nudgebot.session.interfaces.Person`) who also carries heavy items with the
    robot; ``masses``: name -> kg of the scene's objects; ``goal``: where they walk the item (None: no
    goal of their own); ``holding``: the item they carry with the robot from the start (a scene begun in
    co-carry), if any. Stateful: the item held, the lift's integral, the effort so far."""

    def __init__(self, inner: Person, masses: Mapping[str, float], goal: Goal | None = None,
                 config: CoCarryPersonConfig = CoCarryPersonConfig(), holding: str | None = None) -> None:
        self.inner = inner
        self.masses = dict(masses)
        self.goal = goal
        self.config = config
        self.holding: str | None = holding
        self._lift_n = 0.0                  # N, the lift's integral part
        self._aim: tuple[float, ...] | None = None  # the goal's position, 3 floats m world
        self._leading = False
        self._t_grip = 0.0
        self._t_let_go: float | None = None
        self._first_action = True
        self._effort = [0.0, 0.0, 0.0, 0.0]  # s counted, ∫ lift dt (N·s), ∫ |force| dt (N·s), peak |force| (N)

    @property
    def records(self):
        return self.inner.records

    # -- the Person protocol -------------------------------------------------------------------------------
    def on_action_started(self, action: SemanticAction, t: float, aim_of) -> None:
        self.inner.on_action_started(action, t, aim_of)
        if self.holding is None:
            return
        goal = None if self.goal is None else self.goal(action, aim_of)
        self._aim = None if goal is None else tuple(np.asarray(goal[0], dtype=float).tolist())
        self._leading = True
        if self._first_action and self.config.let_go_after_s is not None:
            self._t_let_go = t + self.config.let_go_after_s
        self._first_action = False

    def on_action_completed(self, action: SemanticAction, t: float) -> None:
        self.inner.on_action_completed(action, t)
        self._leading = False
        if action.verb is Verb.CO_CARRY:  # they take hold of it
            self.holding, self._lift_n, self._t_grip, self._first_action = action.item, 0.0, t, True
        elif action.verb is Verb.PLACE:
            self.holding = None

    def step_hand(self, t: float, dt: float, position_of):
        return self.inner.step_hand(t, dt, position_of)

    def quiet_until(self) -> float:
        """As the wrapped person's (``SimulatedHuman.quiet_until``) while no item is held; −inf while one
        is (the grip is a force every period), or when the wrapped person cannot tell."""
        inner = getattr(self.inner, "quiet_until", None)
        return -math.inf if self.holding is not None or inner is None else inner()

    def push_kernel_state(self):
        """The wrapped person's (``SimulatedHuman.push_kernel_state``) while no item is held, else None."""
        inner = getattr(self.inner, "push_kernel_state", None)
        return None if self.holding is not None or inner is None else inner()

    def absorb_push_state(self, state) -> None:
        self.inner.absorb_push_state(state)

    def push_events(self):
        return self.inner.push_events()

    def force(self, t: float, dt: float, ee_position: np.ndarray, ee_quat: np.ndarray, ee_twist: np.ndarray,
              robot_heading) -> np.ndarray:
        """The wrapped person's wrench (6,) [N, N·m] world plus, while they hold an item, their grip."""
        wrench = self.inner.force(t, dt, ee_position, ee_quat, ee_twist, robot_heading)
        if self.holding is None:
            return wrench
        cfg, fade = self.config, 1.0
        if self._t_let_go is not None and t >= self._t_let_go:
            fade = 1.0 - (t - self._t_let_go) / cfg.release_s
            if fade <= 0.0:
                self.holding, self._t_let_go = None, None
                return wrench
        vx, vy, vz = ee_twist[:3].tolist()
        heading = tuple(robot_heading[:3])
        pushing = any(wrench[:3].tolist())
        leading = self._aim is not None and self._leading
        if leading:
            px, py, pz = ee_position.tolist()
            to = (self._aim[0] - px, self._aim[1] - py, self._aim[2] - pz)  # m world
            distance = norm3(*to)
            leading = distance >= cfg.arrived_m
        if leading:
            speed = min(cfg.guide_speed_m_s, cfg.approach_rate_per_s * distance) / max(distance, 1e-9)
            wanted = (to[0] * speed, to[1] * speed, to[2] * speed)  # m/s
        else:
            wanted = (float(heading[0]), float(heading[1]), float(heading[2]))  # along with the robot
        shortfall_z = wanted[2] - vz
        self._lift_n = min(max(self._lift_n + cfg.lift_integral_n_m * shortfall_z * dt, 0.0),
                           1.5 * self.masses.get(self.holding, 0.0) * GRAVITY_M_S2)
        lift = (self._lift_n + cfg.lift_gain_n_s_m * shortfall_z) * fade
        lead = (0.0, 0.0)
        if leading and not pushing:
            lx, ly, _ = bounded3((cfg.lead_gain_n_s_m * (wanted[0] - vx), cfg.lead_gain_n_s_m * (wanted[1] - vy),
                                  0.0), cfg.lead_force_n)
            lead = (lx * fade, ly * fade)
        grip = np.array((lead[0], lead[1], lift, 0.0, 0.0, 0.0))
        total = wrench + grip
        if t - self._t_grip >= 1.0:  # their effort once the handover has settled
            effort = self._effort
            size = math.hypot(*total[:3].tolist())
            effort[0] += dt
            effort[1] += lift * dt
            effort[2] += size * dt
            effort[3] = max(effort[3], size)
        return total

    def effort(self) -> dict[str, float]:
        """What the person felt carrying, from a second after they took hold: the time (s), their mean lift
        (N), the mean and peak size of their whole force on the item (N)."""
        seconds, lift, force, peak = self._effort
        share = 1.0 / seconds if seconds > 0.0 else 0.0
        return {"carried_s": round(seconds, 3), "mean_lift_n": round(lift * share, 2),
                "mean_force_n": round(force * share, 2), "peak_force_n": round(peak, 2)}
