"""One belief update's read-out: the estimated DS action, the weights' ESS, the replenishment, and
the posterior mass per candidate action (made on first read)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from nudgebot.ds import DSAction

if TYPE_CHECKING:
    from nudgebot.belief.filter import BeliefFilter


class BeliefEstimate:
    """One update's read-out. ``mass`` is computed on first access (it is not needed to filter)."""

    __slots__ = ("action", "ess", "resample_rate", "replenished", "_weighed", "_mass", "_filter")

    def __init__(self, action: DSAction, ess: float, resample_rate: float, replenished: int,
                 weighed: tuple, belief: "BeliefFilter") -> None:
        self.action = action                # weighted-mean DS action (x̂*, Â)
        self.ess = ess                      # effective sample size of the weights, in [1, N]
        self.resample_rate = resample_rate  # r = 1 − c used for replenishment
        self.replenished = replenished      # particles replaced this update
        self._weighed = weighed  # the arguments of BeliefFilter._mass, as they were at this update
        self._mass: np.ndarray | None = None
        self._filter = belief

    @classmethod
    def computed(cls, action: DSAction, ess: float, resample_rate: float, replenished: int,
                 mass: np.ndarray) -> "BeliefEstimate":
        """An estimate whose mass (K,) is already known (one made in another process)."""
        estimate = cls.__new__(cls)
        estimate.action, estimate.ess, estimate.resample_rate = action, ess, resample_rate
        estimate.replenished, estimate._weighed, estimate._mass, estimate._filter = replenished, None, mass, None
        return estimate

    @property
    def mass(self) -> np.ndarray:
        """(K,) posterior mass per candidate (dictionary) action, sums to 1 (paper Fig. 3 g)."""
        if self._mass is None:
            self._mass = self._filter._mass(*self._weighed)
        return self._mass
