"""Which object the person's hand is approaching: the belief filter fed hand velocities (docs/design.md "Foundations").

The filter's candidates are point attractors at the objects (translation only, the
paper's default rates), following the objects as they move. A moving hand is
*approaching* the object that holds more than half of the posterior mass, provided it
heads toward it; a still hand stays at the object it reached while it is still there.
Otherwise the hand approaches nothing (None: the prompt's 'Nothing').

Objects that stand at one point (a pot placed on the stove) share their mass; a hand
reaching there reaches for the one that arrived last — the one on top.
"""

from __future__ import annotations

import math
from typing import Mapping

import numpy as np

from nudgebot.belief.filter import BeliefConfig, BeliefFilter
from nudgebot.ds import DSAction, DSActionSet

_IDENTITY = [1.0, 0.0, 0.0, 0.0]  # wxyz: the hand's orientation is not observed
MOVING_M_S = 0.01                  # hand speed above which it is reaching for something
REACHED_M = 0.2                    # a hand this close to an object is at it (the simulated hand hovers 0.12 m above)
HEADING_COS = 0.5                  # a moving hand approaches only what lies within 60° of its heading
COINCIDENT_M = 0.01                # objects this close stand at one point
MOVED_M = 1e-3                     # an object that moved further gets its candidate moved


def coincident(points: np.ndarray) -> np.ndarray:
    """(K, K) bool: which of the objects at ``points`` (K, 3) m world stand at one point (within ``COINCIDENT_M``)."""
    return np.linalg.norm(points[:, None, :] - points[None, :, :], axis=2) <= COINCIDENT_M


def approached(mass: np.ndarray, points: np.ndarray, arrivals: np.ndarray, position: np.ndarray,
               velocity: np.ndarray, close: np.ndarray | None = None) -> int | None:
    """The index of the object a moving hand approaches, or None.

    mass (K,): posterior mass per object; points (K, 3) m world: the objects now; arrivals (K,):
    when each object last moved (larger is later); position, velocity (3,) m, m/s world: the hand;
    close (K, K): :func:`coincident` of ``points``, if the caller keeps it.
    Coincident objects pool their mass; the winner needs more than half of it, must lie within
    ``REACHED_M`` or within 60° of the heading, and is reported as the latest arrival at its point.
    """
    close = coincident(points) if close is None else close  # (K, K)
    pooled = close.astype(float) @ mass  # (K,) each object's mass with its coincident ones'
    best = int(np.argmax(pooled))
    if not pooled[best] > 0.5:
        return None
    offset = points[best] - position
    # ‖·‖ as np.linalg.norm forms it for a vector (the square root of the dot product), without its overhead
    distance, speed = math.sqrt(float(offset @ offset)), math.sqrt(float(velocity @ velocity))
    if distance > REACHED_M and float(offset @ velocity) < HEADING_COS * distance * speed:
        return None
    group = np.flatnonzero(close[best])
    return int(group[np.argmax(arrivals[group])])  # first of the latest, if several arrived together


class HandIntent:
    """State: the filter over the objects ``names``, where they were last seen, when each last moved,
    and the object being approached (or None)."""

    def __init__(self, names: tuple[str, ...], particles: int, confidence: float, rng: np.random.Generator) -> None:
        self.names = names
        self.confidence = confidence  # the filter's fixed c: 1 − c of the particles replenished per update
        self.filter = BeliefFilter(BeliefConfig(particles=particles, observe_rotation=False), rng)
        self.approaching: str | None = None
        self._points: np.ndarray | None = None  # (K, 3) m world: the candidates' points
        self._close: np.ndarray | None = None   # (K, K) bool: coincident(_points), made when they move
        self._arrivals = np.zeros(len(names))    # (K,) the update count at each object's last move
        self._updates = 0

    def update(self, position: np.ndarray, velocity: np.ndarray, positions: Mapping[str, np.ndarray]) -> bool:
        """One observation of the hand, position (3,) m and velocity (3,) m/s world; ``positions``: the
        objects' (3,) m world now. Returns whether :attr:`approaching` changed."""
        names, belief = self.names, self.filter
        self._updates += 1
        points = np.array([positions[n] for n in names], dtype=float)  # (K, 3) m world
        if self._points is None:
            self._set_points(points)
            belief.reset_to(DSAction(position, _IDENTITY))
        elif not np.array_equal(points, self._points):  # most updates: nothing moved
            moved = np.linalg.norm(points - self._points, axis=1) > MOVED_M
            if moved.any():
                self._arrivals[moved] = self._updates
                self._points, self._close = points, coincident(points)
                belief.move_candidates(points)
        if math.sqrt(float(velocity @ velocity)) <= MOVING_M_S:
            # still: it stays at the object it reached while that is within reach, else at none. The
            # filter's answer would not be used, so it does not run (no filter update for a still hand).
            approaching = self._still_at(position)
        else:
            # the simulation's hand is finite by construction: the filter's checks of it are left out
            estimate = belief.update_validated(position, None, velocity, self.confidence, 1.0)
            best = approached(estimate.mass, self._points, self._arrivals, position, velocity, self._close)
            approaching = None if best is None else names[best]
        changed = approaching != self.approaching
        self.approaching = approaching
        return changed

    def _set_points(self, points: np.ndarray) -> None:
        k = len(self.names)
        self._points = points
        self._close = coincident(points)
        self.filter.set_candidates(DSActionSet(points, np.tile(_IDENTITY, (k, 1)), np.full(k, -0.5), np.full(k, -0.75)))

    def _still_at(self, position: np.ndarray) -> str | None:
        if self.approaching is None:
            return None
        index = self.names.index(self.approaching)
        offset = self._points[index] - position
        if math.sqrt(float(offset @ offset)) > REACHED_M:
            return None  # it was taken away, or the hand never got there
        group = np.flatnonzero(self._close[index])
        return self.names[int(group[np.argmax(self._arrivals[group])])]
