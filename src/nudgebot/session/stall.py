"""Is the running action still getting closer to its attractor? (issue 21: never sit still for 30 s)

A linear DS converges exponentially: with A_p = −0.5 /s the distance to the
attractor falls by a fifth in under half a second once the soft start is over.
:class:`StallWatch` keeps a *mark*: the distance when progress was last seen.
Progress is the pose error falling to ``1 − progress_fraction`` of the mark, a tenth
(or within the completion tolerance, where completion takes over): an arm with
joint friction covers its last centimetres several times slower than the DS asks
(franky-sim's FR3 at 3–4 mm/s from 4 cm), and a fifth failed it there. An action that
makes no progress for ``patience_s(mark) = base_s + ‖Δp‖ / speed + angle / rate``
has stalled: the bound scales with how far it still has to go. The session then
emits ``action_stalled`` and hands control back to the planner.

Pose error is scaled by the completion tolerances, so translation and rotation
count alike (a tilt moves 20° and no distance at all).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

from nudgebot._checks import positive_fields
from nudgebot.errors import NudgebotError


@dataclass(frozen=True)
class StallConfig:
    """base_s: patience at the attractor, s; speed_m_s, rate_rad_s: slowest average speed and turn rate
    that still count as on the way (patience grows by distance / speed); progress_fraction: the share of
    the marked error that must go before progress is seen; tolerance_m, tolerance_rad: completion radius
    and angle, below which the error counts as nothing left to do."""

    base_s: float = 1.5
    speed_m_s: float = 0.1
    rate_rad_s: float = 0.5
    progress_fraction: float = 0.1
    tolerance_m: float = 0.02
    tolerance_rad: float = 0.06

    def __post_init__(self) -> None:
        positive_fields(self, "base_s", "speed_m_s", "rate_rad_s", "tolerance_m", "tolerance_rad")
        if not 0.0 < self.progress_fraction < 1.0:
            raise NudgebotError(f"StallConfig.progress_fraction: expected a number in (0, 1), "
                                f"got {self.progress_fraction!r}")


class Stall(NamedTuple):
    """A stalled action: how far it still is (m, rad) and how long it has made no progress (s)."""

    distance_m: float
    angle_rad: float
    still_s: float


class StallWatch:
    """State: the mark (time, scaled error, patience) of the last progress, None before the first step."""

    def __init__(self, config: StallConfig = StallConfig()) -> None:
        self.config = config
        self._mark: tuple[float, float, float] | None = None

    def reset(self) -> None:
        """A new attractor, or a person let go: progress is measured afresh from the next step."""
        self._mark = None

    def patience_s(self, distance_m: float, angle_rad: float) -> float:
        """How long no progress is tolerated this far (``distance_m``, ``angle_rad``) from the attractor."""
        cfg = self.config
        return cfg.base_s + distance_m / cfg.speed_m_s + angle_rad / cfg.rate_rad_s

    def update(self, t: float, distance_m: float, angle_rad: float) -> Stall | None:
        """One check at sim time ``t`` (s) with the pose error to the attractor (m, rad): a Stall, or None."""
        cfg = self.config
        scaled = max(distance_m / cfg.tolerance_m, angle_rad / cfg.tolerance_rad)  # multiples of the tolerance
        mark = self._mark
        if mark is None or scaled <= 1.0 or scaled <= (1.0 - cfg.progress_fraction) * mark[1]:
            self._mark = (t, scaled, self.patience_s(distance_m, angle_rad))
            return None
        still = t - mark[0]
        if still < mark[2]:
            return None
        self._mark = (t, scaled, self.patience_s(distance_m, angle_rad))  # one report per stretch
        return Stall(distance_m, angle_rad, still)
