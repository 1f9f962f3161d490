"""The session's configuration: loop rates, filter sizes, correction and completion thresholds."""

from __future__ import annotations

from dataclasses import dataclass, field

from nudgebot.belief.filter import BeliefConfig
from nudgebot.control.confidence import ConfidenceConfig
from nudgebot.control.impedance import ImpedanceConfig
from nudgebot.errors import NudgebotError
from nudgebot.planner.conformal import AskConfig
from nudgebot.session.co_carry import CoCarryConfig
from nudgebot.session.contact import ContactConfig
from nudgebot.session.correction import CorrectionConfig


@dataclass(frozen=True)
class SessionConfig:
    """Rates (Hz), filter sizes, correction and completion thresholds of one session (SI units)."""

    belief_hz: float = 100.0
    belief_worker: bool = True            # the filter in a child process, one belief period behind
                                          # (nudgebot.belief.worker); False: inside the control loop
    hand_hz: float = 20.0
    record_hz: float = 50.0
    hand_particles: int = 200
    hand_confidence: float = 0.8          # the hand filter's fixed c: 20 % replenished per update
    complete_position_m: float = 0.02
    complete_angle_rad: float = 0.06
    complete_speed_m_s: float = 0.03
    action_timeout_s: float = 40.0
    replan_after_hold_s: float = 2.0      # after a failed decision, ask again this much later
    start_ramp_s: float = 0.6             # a new DS's velocity ramps up over this time
    reach_check: bool = True              # offer only actions the arm can reach from rest (nudgebot.robot.reach)
    route: bool = True                    # via poses where the straight line cannot be followed
                                          # (nudgebot.task.route); False: always straight, as in the paper
    feedforward: bool = True              # feed the DS's acceleration forward through the arm's inertia
                                          # (nudgebot.control.feedforward); False: the paper's damping-only law
    first_query_s: float = 0.0            # sim time of the first planner query
    pace_planner: bool = True
    prefetch_planner: bool = True         # while an action runs, the planner prepares the next prompt
    confidence: ConfidenceConfig = field(default_factory=ConfidenceConfig)
    impedance: ImpedanceConfig = field(default_factory=ImpedanceConfig)
    belief: BeliefConfig = field(default_factory=lambda: BeliefConfig(particles=300))
    correction: CorrectionConfig = field(default_factory=CorrectionConfig)
    contact: ContactConfig = field(default_factory=ContactConfig)  # the force estimate's tare and thresholds
    co_carry: CoCarryConfig = field(default_factory=CoCarryConfig)  # the mode for heavy items (session.co_carry)
    ask: AskConfig | None = None          # asking by waiting when the planner is unsure (session.asking); None: off

    def __post_init__(self) -> None:
        if not 100.0 <= self.belief_hz <= 1000.0:
            raise NudgebotError(f"SessionConfig.belief_hz: expected 100–1000 Hz, got {self.belief_hz}")
        for name, kind in (("confidence", ConfidenceConfig), ("impedance", ImpedanceConfig), ("belief", BeliefConfig),
                           ("correction", CorrectionConfig), ("contact", ContactConfig),
                           ("co_carry", CoCarryConfig)):
            if not isinstance(getattr(self, name), kind):
                raise NudgebotError(f"SessionConfig.{name}: expected a {kind.__name__}, got "
                                    f"{type(getattr(self, name)).__name__}")
        if self.ask is not None and not isinstance(self.ask, AskConfig):
            raise NudgebotError(f"SessionConfig.ask: expected an AskConfig or None, got {type(self.ask).__name__}")
