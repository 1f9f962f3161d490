"""Co-carry, the paper's mode "for assisting the human with manipulating heavy items" (docs/design.md
"Co-carry").

The mode begins when the action ``co-carry 'item'`` completes: the person takes hold of the heavy
item the robot holds, and from then on both hold it. While it lasts:

- the robot bears ``robot_share`` of the item's weight: its payload (the weight its command carries
  and its force estimate leaves out) goes from the whole item to that share over ``handover_s``, so
  the rest is the person's to lift and a person lifting it is not read as a push;
- its actions (move and place only) run at ``gain_scale`` of the damping: compliant, following;
- a *lead* is told from a *correction*: contact whose force points along the way to the running
  action's attractor (within ``lead_angle_deg``) is the person walking the item where the plan goes,
  and starts no interaction; a force elsewhere is a correction, detected and mapped as any push;
- the person letting go shows as the part of the weight they carried pulling the hand down: a mostly
  vertical force of at least ``let_go_share`` of their share, for ``let_go_s``. The robot then takes
  the whole weight, holds the item where it is, compliant, and says so.

Placing the item ends the mode too. Pure bookkeeping and arithmetic: the session acts on it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nudgebot._checks import check_positive
from nudgebot.errors import NudgebotError

__all__ = ["CoCarry", "CoCarryConfig", "lead_agrees"]

GRAVITY_M_S2 = 9.81


@dataclass(frozen=True)
class CoCarryConfig:
    """robot_share: the fraction of the item's weight the robot bears in co-carry (the person lifts the
    rest); handover_s: the time (s) over which its payload goes from the whole item to that share;
    gain_scale: the fraction of the damping its actions run at; lead_angle_deg: a lead within this angle
    of the way to the attractor agrees with the plan; let_go_share, let_go_s: a downward force of at
    least this fraction of the person's share (N), at least twice its horizontal part, held for
    let_go_s (s), is the person letting go."""

    robot_share: float = 0.6
    handover_s: float = 0.5
    gain_scale: float = 0.5
    lead_angle_deg: float = 35.0
    let_go_share: float = 0.6
    let_go_s: float = 0.05

    def __post_init__(self) -> None:
        check_positive("CoCarryConfig", handover_s=self.handover_s, let_go_s=self.let_go_s)
        for name, low in (("robot_share", 0.0), ("gain_scale", None), ("let_go_share", None)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                    (0.0 <= value if low == 0.0 else 0.0 < value) and value < 1.0):
                interval = "[0, 1)" if low == 0.0 else "(0, 1)"
                raise NudgebotError(f"CoCarryConfig.{name}: expected a fraction in {interval}, got {value!r}")
        if not 0.0 < self.lead_angle_deg < 90.0:
            raise NudgebotError(f"CoCarryConfig.lead_angle_deg: expected 0–90°, got {self.lead_angle_deg!r}")


def lead_agrees(force_n: np.ndarray, to_attractor_m: np.ndarray, cos_limit: float) -> bool:
    """A lead of ``force_n`` (3,) N world agrees with a motion still ``to_attractor_m`` (3,) m world from
    its attractor: it points along that way within the angle whose cosine is ``cos_limit`` (nothing
    left to go: no lead agrees)."""
    size_f = math.hypot(*force_n.tolist())
    size_d = math.hypot(*to_attractor_m.tolist())
    if size_f == 0.0 or size_d < 1e-3:
        return False
    return float(np.dot(force_n, to_attractor_m)) >= cos_limit * size_f * size_d


class CoCarry:
    """The mode's state in one session: the item carried together (None: not in co-carry), its mass,
    when the mode began, the lead seen in the running action, the let-go watch."""

    def __init__(self, config: CoCarryConfig = CoCarryConfig()) -> None:
        if not isinstance(config, CoCarryConfig):
            raise NudgebotError(f"CoCarry: expected a CoCarryConfig, got {type(config).__name__}")
        self.config = config
        self.item: str | None = None
        self.mass_kg = 0.0
        self.t_enter = 0.0
        self.lead_told = False           # a lead in agreement was reported during the running action
        self.leading = False             # the contact now is a lead in agreement (until it ends or turns)
        self._down_since: float | None = None
        self._cos_lead = math.cos(math.radians(config.lead_angle_deg))

    @property
    def active(self) -> bool:
        return self.item is not None

    def enter(self, item: str, mass_kg: float, t: float) -> None:
        """The person took hold of ``item`` (``mass_kg``) at time t (s)."""
        self.item, self.mass_kg, self.t_enter = item, float(mass_kg), float(t)
        self._down_since = None
        self.lead_told = self.leading = False

    def end(self) -> str | None:
        """The mode is over (placed, or let go of); returns the item."""
        item, self.item = self.item, None
        self._down_since = None
        return item

    def person_share_n(self) -> float:
        """The weight (N) the person lifts once the handover is done."""
        return (1.0 - self.config.robot_share) * self.mass_kg * GRAVITY_M_S2

    def handing_over(self, t: float) -> bool:
        return self.active and t - self.t_enter < self.config.handover_s

    def payload_kg(self, t: float) -> float:
        """The mass (kg) the robot's model should carry at time t: the whole item, falling to its share
        over the handover."""
        if not self.active:
            return self.mass_kg
        done = min(1.0, max(0.0, (t - self.t_enter) / self.config.handover_s))
        return self.mass_kg * (1.0 - done * (1.0 - self.config.robot_share))

    def agrees(self, force_n: np.ndarray, hand_m: np.ndarray, attractor_m: np.ndarray) -> bool:
        """The contact ``force_n`` (3,) N world at the hand ``hand_m`` (3,) m is a lead toward the running
        action's ``attractor_m`` (3,) m (no correction)."""
        return lead_agrees(force_n, attractor_m - hand_m, self._cos_lead)

    def lead(self, force_n: np.ndarray, hand_m: np.ndarray, attractor_m: np.ndarray, contact_on_n: float
             ) -> tuple[bool, bool]:
        """Contact of ``force_n`` (3,) N world (bias removed) at ``hand_m`` (3,) m during an action bound for
        ``attractor_m`` (3,) m: (whether it is a lead where the plan goes, whether it is the action's first
        to report). A lead that has faded below ``contact_on_n`` (N) stays one until contact ends: its
        remainder points anywhere."""
        if self.leading and math.hypot(*force_n.tolist()) < contact_on_n:
            return True, False
        self.leading = self.agrees(force_n, hand_m, attractor_m)
        first = self.leading and not self.lead_told
        self.lead_told = self.lead_told or first
        return self.leading, first

    def action_started(self) -> None:
        """A new action: no lead seen in it yet."""
        self.lead_told = self.leading = False

    def let_go(self, t: float, force_n: np.ndarray) -> bool:
        """Step the let-go watch at time t with the force estimate ``force_n`` (3,) N world (bias removed):
        True once the person's share has pulled the hand down for ``let_go_s``."""
        cfg = self.config
        if not self.active or self.handing_over(t):
            return False
        fx, fy, fz = force_n.tolist()
        down = -fz >= cfg.let_go_share * self.person_share_n() and -fz >= 2.0 * math.hypot(fx, fy)
        if not down:
            self._down_since = None
            return False
        if self._down_since is None:
            self._down_since = t
        return t - self._down_since >= cfg.let_go_s
