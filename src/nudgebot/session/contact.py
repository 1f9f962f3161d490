"""Contact from an imperfect wrench estimate: the bias tared, the thresholds set by the noise floor.

No arm's external-force estimate reads zero when nobody touches it: a real FR3's ``O_F_ext_hat_K``
carries a bias of a few newtons and drifts, a momentum observer reads what its model leaves out
(the friction band of :mod:`nudgebot.robot.friction` removes most of it), and a held payload the arm
was not told about reads as a steady push. So the session measures the estimate first, while the arm
is still and nobody touches it (the tare, the first ``tare_s`` of a session, skipping the first
``settle_s`` of the estimator's start-up), and from then on:

- the bias (3,) N is subtracted from every estimate;
- contact starts above ``max(floor, k_on · noise)`` and ends below ``max(release floor, k_off · noise)``,
  with ``noise`` the RMS of the tared samples about their mean (N);
- the moment (3,) N·m is tared the same way, on its own (bias, noise RMS and thresholds in N·m, with
  their own floors): a person who only twists the hand pushes no force at all, and the moment's noise
  (an observer's friction residue, a payload's lever) is not the force's;
- while the arm holds between actions with nothing near the release threshold, each bias follows the
  estimate slowly (time constant ``drift_s``): a drift, not a touch;
- :meth:`ForceBaseline.absorb` takes a steady wrench the session has ruled out as a person (an
  interaction that moved nothing) into the biases at once.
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
    """The estimate's biases, force (3,) N and moment (3,) N·m, their noise floors, and the thresholds
    they give (N, N·m).

    ``floor_on_n`` / ``floor_off_n``: the smallest force thresholds, whatever the noise (a person's touch
    meant as one is above ``floor_on_n``); ``floor_on_nm`` / ``floor_off_nm`` the moment's (a twist of
    the hand meant as one is above ``floor_on_nm``)."""

    def __init__(self, config: ContactConfig, floor_on_n: float, floor_off_n: float,
                 floor_on_nm: float = 1.0, floor_off_nm: float = 0.3) -> None:
        if not isinstance(config, ContactConfig):
            raise NudgebotError(f"ForceBaseline: expected a ContactConfig, got {type(config).__name__}")
        for name, on, off in (("force", floor_on_n, floor_off_n), ("moment", floor_on_nm, floor_off_nm)):
            if not 0.0 < off <= on:
                raise NudgebotError(f"ForceBaseline: expected 0 < release floor <= contact floor ({name}), "
                                    f"got {off} and {on}")
        self.config = config
        self._floors = (float(floor_on_n), float(floor_off_n), float(floor_on_nm), float(floor_off_nm))
        self.bias = np.zeros(3)         # (3,) N world
        self.bias_moment = np.zeros(3)  # (3,) N·m world
        self.noise_n = 0.0
        self.noise_nm = 0.0
        self._samples: list[np.ndarray] = []  # (6,) [N, N·m]; a force-only estimate's moment reads 0
        self.tared = False
        self.on_n, self.off_n, self.on_nm, self.off_nm = self._floors

    def tare_sample(self, t: float, wrench: np.ndarray | None) -> None:
        """A sample of the estimate (6,) [N, N·m] world (or (3,) N; None: the arm has none) at time ``t``
        during the tare; the first one at or after ``tare_s`` ends it."""
        if self.tared:
            return
        cfg = self.config
        if t >= cfg.tare_s:
            self._finish_tare()
            return
        if wrench is not None and t >= cfg.settle_s:
            sample = np.zeros(6)
            sample[:len(wrench[:6])] = wrench[:6]
            self._samples.append(sample)

    def _finish_tare(self) -> None:
        self.tared = True
        if self._samples:
            samples = np.array(self._samples)  # (k, 6) [N, N·m]
            mean = samples.mean(axis=0)
            self.bias, self.bias_moment = mean[:3].copy(), mean[3:].copy()
            spread = (samples - mean) ** 2
            self.noise_n = math.sqrt(float(np.mean(np.sum(spread[:, :3], axis=1))))
            self.noise_nm = math.sqrt(float(np.mean(np.sum(spread[:, 3:], axis=1))))
        self._samples = []
        cfg, floors = self.config, self._floors
        self.on_n = max(floors[0], cfg.on_noise_factor * self.noise_n)
        self.off_n = max(floors[1], cfg.off_noise_factor * self.noise_n)
        self.on_nm = max(floors[2], cfg.on_noise_factor * self.noise_nm)
        self.off_nm = max(floors[3], cfg.off_noise_factor * self.noise_nm)

    def corrected(self, wrench: np.ndarray) -> np.ndarray:
        """The estimate's force (3,) N less its bias (a new array)."""
        return wrench[:3] - self.bias

    def corrected_moment(self, wrench: np.ndarray) -> np.ndarray:
        """The estimate's moment (3,) N·m less its bias (a new array; an estimate of force alone: 0)."""
        if len(wrench) < 6:
            return np.zeros(3)
        return wrench[3:6] - self.bias_moment

    def follow(self, wrench: np.ndarray | None, dt: float) -> None:
        """The arm holds between actions: let each bias follow its part of the estimate (6,) [N, N·m] when
        that is below its release threshold after correction (a slow drift), time constant ``drift_s``."""
        if wrench is None or not self.tared:
            return
        rate = min(1.0, dt / self.config.drift_s)
        offset = self.corrected(wrench)
        if float(np.dot(offset, offset)) < self.off_n * self.off_n:
            self.bias += rate * offset
        if len(wrench) >= 6:
            offset = self.corrected_moment(wrench)
            if float(np.dot(offset, offset)) < self.off_nm * self.off_nm:
                self.bias_moment += rate * offset

    def absorb(self, wrench: np.ndarray | None) -> None:
        """Take the steady wrench (6,) [N, N·m] now estimated into the biases: it is not a person."""
        if wrench is not None:
            self.bias = np.array(wrench[:3], dtype=float)
            if len(wrench) >= 6:
                self.bias_moment = np.array(wrench[3:6], dtype=float)
