"""Which object the person's hand is approaching: the belief filter fed hand velocities (DESIGN.md).

The filter's candidates are point attractors at the objects (translation only, the
paper's default rates); the hand is *approaching* the object that holds more than half
of the posterior mass while it moves, and stays at the object it reached while still.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from nudgebot.actions import DSActionSet
from nudgebot.belief import BeliefConfig, BeliefFilter
from nudgebot.ds import DSAction

_IDENTITY = [1.0, 0.0, 0.0, 0.0]  # wxyz: the hand's orientation is not observed
MOVING_M_S = 0.01                  # hand speed above which it is reaching for something


class HandIntent:
    """State: the filter over the objects ``names`` and the object being approached (or None)."""

    def __init__(self, names: tuple[str, ...], particles: int, confidence: float, rng: np.random.Generator) -> None:
        self.names = names
        self.confidence = confidence  # the filter's fixed c: 1 − c of the particles replenished per update
        self.filter = BeliefFilter(BeliefConfig(particles=particles, observe_rotation=False), rng)
        self.approaching: str | None = None

    def update(self, position: np.ndarray, velocity: np.ndarray, positions: Mapping[str, np.ndarray]) -> bool:
        """One observation of the hand, position (3,) m and velocity (3,) m/s world; ``positions``: the
        objects' (3,) m world (read on the first call). Returns whether :attr:`approaching` changed."""
        names, belief = self.names, self.filter
        if belief.candidates is None:
            points = np.array([positions[n] for n in names])
            belief.set_candidates(DSActionSet(points, np.tile(_IDENTITY, (len(names), 1)),
                                              np.full(len(names), -0.5), np.full(len(names), -0.75)))
            belief.reset_to(DSAction(position, _IDENTITY))
        speed = float(np.linalg.norm(velocity))
        if speed <= MOVING_M_S:
            # still: it stays at the object it reached (or at none). The filter's answer would not be
            # used, so it does not run (no filter update for a still hand).
            return False
        estimate = belief.update(position, None, velocity, self.confidence)
        best = int(np.argmax(estimate.mass))
        approaching = names[best] if estimate.mass[best] > 0.5 else None
        changed = approaching != self.approaching
        self.approaching = approaching
        return changed
