"""One belief update's read-out: the estimated DS action, the weights' ESS, the replenishment, and
the posterior mass per candidate action (made on first read)."""

from __future__ import annotations

import numpy as np

from nudgebot.belief.kernels import posterior_mass
from nudgebot.ds import DSAction


class BeliefEstimate:
    """One update's read-out. ``mass`` is computed on first access (it is not needed to filter)."""

    __slots__ = ("action", "ess", "resample_rate", "replenished", "_weighed", "_mass")

    def __init__(self, action: DSAction, ess: float, resample_rate: float, replenished: int,
                 weighed: tuple | None) -> None:
        self.action = action                # weighted-mean DS action (x̂*, Â)
        self.ess = ess                      # effective sample size of the weights, in [1, N]
        self.resample_rate = resample_rate  # r = 1 − c used for replenishment
        self.replenished = replenished      # particles replaced this update
        self._weighed = weighed  # the arguments of kernels.posterior_mass, as they were at this update
        self._mass: np.ndarray | None = None

    @classmethod
    def computed(cls, action: DSAction, ess: float, resample_rate: float, replenished: int,
                 mass: np.ndarray) -> "BeliefEstimate":
        """An estimate whose mass (K,) is already known (one made in another process)."""
        estimate = cls(action, ess, resample_rate, replenished, None)
        estimate._mass = mass
        return estimate

    @property
    def weighed_state(self) -> np.ndarray | None:
        """(10, N) the particles as this update weighed them (before resampling); None if made elsewhere."""
        return None if self._weighed is None else self._weighed[0]

    @property
    def mass_made(self) -> bool:
        """Whether :attr:`mass` has been computed (it is, on first read)."""
        return self._mass is not None

    @property
    def mass(self) -> np.ndarray:
        """(K,) posterior mass per candidate (dictionary) action, sums to 1 (paper Fig. 3 g)."""
        if self._mass is None:
            self._mass = posterior_mass(*self._weighed)
        return self._mass
