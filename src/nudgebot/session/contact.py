"""Contact from an imperfect force estimate: the bias tared, the thresholds set by the noise floor.

No arm's external-force estimate reads zero when nobody touches it: a real FR3's ``O_F_ext_hat_K``
carries a bias of a few newtons and drifts, a momentum observer reads what its model leaves out
(the friction band of :mod:`nudgebot.robot.friction` removes most of it), and a held payload the arm
was not told about reads as a steady push. So the session measures the estimate first, while the arm
is still and nobody touches it (the tare, the first ``tare_s`` of a session, skipping the first
``settle_s`` of the estimator's start-up), and from then on:

- the bias (3,) N is subtracted from every estimate;
- contact starts above ``max(floor, k_on · noise)`` and ends below ``max(release floor, k_off · noise)``,
  with ``noise`` the RMS of the tared samples about their mean (N);
- while the arm holds between actions with nothing near the release threshold, the bias follows the
  estimate slowly (time constant ``drift_s``): a drift, not a touch;
- :meth:`ForceBaseline.absorb` takes a steady force the session has ruled out as a person (an
  interaction that moved nothing) into the bias at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nudgebot._checks import check_nonnegative, check_positive
from nudgebot.errors import NudgebotError

__all__ = ["ContactConfig", "ForceBaseline"]


@dataclass(frozen=True)
class ContactConfig:
    """tare_s, settle_s: the tare window at the start of a session and its skipped start-up (s);
    on_noise_factor, off_noise_factor: the contact thresholds in units of the tared noise RMS;
    drift_s: time constant (s) of the bias's slow follow while the arm holds between actions."""

    tare_s: float = 0.3
    settle_s: float = 0.1
    on_noise_factor: float = 6.0
    off_noise_factor: float = 3.0
    drift_s: float = 5.0

    def __post_init__(self) -> None:
        check_positive("ContactConfig", tare_s=self.tare_s, drift_s=self.drift_s,
                       on_noise_factor=self.on_noise_factor, off_noise_factor=self.off_noise_factor)
        check_nonnegative("ContactConfig", settle_s=self.settle_s)
        if not self.settle_s < self.tare_s:
            raise NudgebotError(f"ContactConfig: expected settle_s < tare_s, got {self.settle_s} and {self.tare_s} s")
        if not self.off_noise_factor <= self.on_noise_factor:
            raise NudgebotError(f"ContactConfig: expected off_noise_factor <= on_noise_factor, got "
                                f"{self.off_noise_factor} and {self.on_noise_factor}")


class ForceBaseline:
    """The estimate's bias (3,) N and noise floor (N), and the thresholds they give (N).

    ``floor_on_n`` / ``floor_off_n``: the smallest thresholds, whatever the noise (a person's touch
    meant as one is above ``floor_on_n``)."""

    def __init__(self, config: ContactConfig, floor_on_n: float, floor_off_n: float) -> None:
        if not isinstance(config, ContactConfig):
            raise NudgebotError(f"ForceBaseline: expected a ContactConfig, got {type(config).__name__}")
        self.config = config
        self._floors = (float(floor_on_n), float(floor_off_n))
        self.bias = np.zeros(3)  # (3,) N world
        self.noise_n = 0.0
        self._samples: list[np.ndarray] = []
        self.tared = False
        self.on_n, self.off_n = self._floors

    def tare_sample(self, t: float, force: np.ndarray | None) -> None:
        """A sample of the estimate (3,) N world (None: the arm has none) at time ``t`` during the tare;
        the first one at or after ``tare_s`` ends it."""
        if self.tared:
            return
        cfg = self.config
        if t >= cfg.tare_s:
            self._finish_tare()
            return
        if force is not None and t >= cfg.settle_s:
            self._samples.append(np.array(force[:3], dtype=float))

    def _finish_tare(self) -> None:
        self.tared = True
        if self._samples:
            samples = np.array(self._samples)  # (k, 3) N
            self.bias = samples.mean(axis=0)
            self.noise_n = math.sqrt(float(np.mean(np.sum((samples - self.bias) ** 2, axis=1))))
        self._samples = []
        cfg = self.config
        self.on_n = max(self._floors[0], cfg.on_noise_factor * self.noise_n)
        self.off_n = max(self._floors[1], cfg.off_noise_factor * self.noise_n)

    def corrected(self, force: np.ndarray) -> np.ndarray:
        """The estimate (3,) N less the bias (a new array)."""
        return force[:3] - self.bias

    def follow(self, force: np.ndarray | None, dt: float) -> None:
        """The arm holds between actions: let the bias follow a force (3,) N that is below the release
        threshold after correction (a slow drift) with time constant ``drift_s``."""
        if force is None or not self.tared:
            return
        offset = force[:3] - self.bias
        if float(np.dot(offset, offset)) < self.off_n * self.off_n:
            self.bias += min(1.0, dt / self.config.drift_s) * offset

    def absorb(self, force: np.ndarray | None) -> None:
        """Take the steady force (3,) N now estimated into the bias: it is not a person."""
        if force is not None:
            self.bias = np.array(force[:3], dtype=float)
