"""The 1 kHz law the session applies: the tracked DS's velocity, ramped in after a start, the
confidence it is followed with, and the compliant wrench −c D(c) (ẋ − ẋ_d) [+ c Λ ẍ_d].

It runs on plain floats (numpy's per-call overhead on 6-vectors would dominate at 1 kHz): the
scalar forms of the DS field, the confidence monitor and the impedance law.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from nudgebot.control.confidence import Confidence, ConfidenceConfig, ConfidenceMonitor
from nudgebot.control.feedforward import desired_acceleration, feedforward_wrench
from nudgebot.control.impedance import ImpedanceConfig, impedance_wrench_scalar
from nudgebot.ds import DSAction


class CompliantController:
    """State: the confidence monitor, when the current start ramp ends, and the arm's inertia Λ (6, 6)
    world if fed forward (set by the session at the belief rate: Λ(q) changes slowly with q)."""

    def __init__(self, confidence: ConfidenceConfig, impedance: ImpedanceConfig, start_ramp_s: float,
                 dt_s: float) -> None:
        self.monitor = ConfidenceMonitor(confidence, dt_s)
        self.impedance = impedance
        self.start_ramp_s = start_ramp_s
        self.inertia: np.ndarray | None = None
        self._ramp_until = 0.0
        self._ramp_from = 0.0

    def start(self, t: float, ramp_from: float = 0.0) -> None:
        """A new DS starts at sim time t (s): confident, its velocity ramped in from ``ramp_from`` of it
        (0: from rest; more when the arm already moves its way, as at a route's via)."""
        self.monitor.reset()
        self._ramp_until = t + self.start_ramp_s
        self._ramp_from = min(max(float(ramp_from), 0.0), 1.0)

    def ramp(self, t: float) -> float:
        """The start ramp's factor in [0, 1] at time t (s)."""
        # clamped: the ramp's end is a float sum, so t may sit a hair before its start
        if t >= self._ramp_until:
            return 1.0
        rest = max(0.0, 1.0 - (self._ramp_until - t) / self.start_ramp_s)
        return self._ramp_from + (1.0 - self._ramp_from) * rest

    def command(self, tracked: DSAction, ee_position: np.ndarray, ee_quat: np.ndarray, twist: Sequence[float],
                ramp: float, held: bool, gain_scale: float
                ) -> tuple[tuple[float, ...], tuple[float, ...], Confidence, float, float]:
        """The wrench for one period. ee_position (3,) m, ee_quat (4,) wxyz, twist 6 floats [m/s, rad/s],
        world; ``held``: someone touches the arm (the full tracking error counts).

        Returns (wrench 6 floats [N, N·m] world, desired twist 6 floats world, the confidence,
        g_trans N·s/m, g_rot N·m·s/rad: the effective damping c·D(c))."""
        unramped = desired = tracked.velocity_scalar(ee_position, ee_quat)  # 6 floats, world
        if ramp < 1.0:  # soft start of a new DS from rest: no jolt, no spurious tracking error
            vx, vy, vz, wx, wy, wz = desired
            desired = (vx * ramp, vy * ramp, vz * ramp, wx * ramp, wy * ramp, wz * ramp)
        confidence = self.monitor.update_scalar(twist, desired, held=held)
        feedforward = None
        if self.inertia is not None:  # the DS's own acceleration, fed forward (nudgebot.control.feedforward)
            accel = desired_acceleration(twist, unramped, tracked.gain_floats, ramp,
                                         0.0 if ramp >= 1.0 else (1.0 - self._ramp_from) / self.start_ramp_s)
            feedforward = feedforward_wrench(self.inertia, accel, gain_scale * confidence.trans,
                                             gain_scale * confidence.rot)
        command, g_trans, g_rot = impedance_wrench_scalar(twist, desired, confidence.trans, confidence.rot,
                                                          self.impedance, gain_scale, feedforward)
        return command, desired, confidence, g_trans, g_rot
