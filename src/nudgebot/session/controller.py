"""The 1 kHz law the session applies: the tracked DS's velocity, ramped in after a start, the
confidence it is followed with, and the compliant wrench −c D(c) (ẋ − ẋ_d) [+ c Λ ẍ_d].

One call of the compiled kernel (:mod:`nudgebot.control.kernel`) per period, for either arm.
"""

from __future__ import annotations

import numpy as np

from nudgebot.control import kernel
from nudgebot.control.confidence import Confidence, ConfidenceConfig, ConfidenceMonitor
from nudgebot.control.impedance import ImpedanceConfig
from nudgebot.ds import DSAction
from nudgebot.errors import NudgebotError


class CompliantController:
    """State: the confidence monitor, when the current start ramp ends, and the arm's inertia Λ (6, 6)
    world if fed forward (set by the session at the belief rate: Λ(q) changes slowly with q)."""

    def __init__(self, confidence: ConfidenceConfig, impedance: ImpedanceConfig, start_ramp_s: float,
                 dt_s: float) -> None:
        self._built_with = (confidence, impedance, start_ramp_s, dt_s)
        self.monitor = ConfidenceMonitor(confidence, dt_s)
        self.impedance = impedance
        self.start_ramp_s = start_ramp_s
        self.inertia: np.ndarray | None = None
        self._ramp_until = 0.0
        self._ramp_from = 0.0
        self._impedance = kernel.impedance_params(impedance)
        self._out = np.zeros(kernel.OUT_SIZE)  # the kernel's output (nudgebot.control.kernel)
        self._no_inertia = np.zeros((6, 6))
        # views of the output, handed out by command: valid until the next call
        self._wrench = self._out[kernel.OUT_WRENCH:kernel.OUT_WRENCH + 6]
        self._desired = self._out[kernel.OUT_DESIRED:kernel.OUT_DESIRED + 6]
        self._step = kernel.control_step

    def warm_up(self, tracked: DSAction, ee_position: np.ndarray, ee_quat: np.ndarray, twist: np.ndarray) -> None:
        """Load the compiled kernel before a loop starts, for arrays like these (the arm's first state):
        numba compiles or reads its cache on a kernel's first call (0.1–2 s, docs/performance.md), which a
        real arm's 1 kHz loop must not wait for. A throwaway controller runs it: this one's state is untouched."""
        scratch = CompliantController(*self._built_with)
        scratch.command(tracked, ee_position, ee_quat, twist, 1.0, False, 1.0)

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

    def kernel_args(self, tracked: DSAction, held: bool, gain_scale: float) -> tuple:
        """The control kernel's state for a compiled caller that runs several periods itself (the simulated
        arm's quiet batch): (ds (13,), ramp_until s, ramp_from, start_ramp_s s, held, gain_scale, Λ (6, 6),
        feedforward, impedance (8,), limits (6,), monitor (8,), errors (2, W), out (17,)); the arrays are live."""
        inertia, monitor = self.inertia, self.monitor
        return (tracked.packed, float(self._ramp_until), float(self._ramp_from), float(self.start_ramp_s),
                bool(held), float(gain_scale),
                self._no_inertia if inertia is None else inertia, inertia is not None, self._impedance,
                monitor.limits, monitor.state, monitor.errors, self._out)

    def last_command(self) -> tuple[np.ndarray, np.ndarray, Confidence, float, float]:
        """What the last period's command (this controller's or a compiled caller's with :meth:`kernel_args`)
        gave, as :meth:`command` returns it."""
        c, c_trans, c_rot, g_trans, g_rot = self._out[kernel.OUT_C:].tolist()
        return self._wrench, self._desired, Confidence(c, c_trans, c_rot), g_trans, g_rot

    def command(self, tracked: DSAction, ee_position: np.ndarray, ee_quat: np.ndarray, twist: np.ndarray,
                ramp: float, held: bool, gain_scale: float
                ) -> tuple[np.ndarray, np.ndarray, Confidence, float, float]:
        """The wrench for one period. ee_position (3,) m, ee_quat (4,) wxyz, twist (6,) [m/s, rad/s],
        world; ``held``: someone touches the arm (the full tracking error counts).

        Returns (wrench (6,) [N, N·m] world, desired twist (6,) world — views, valid until the next call —,
        the confidence, g_trans N·s/m, g_rot N·m·s/rad: the effective damping c·D(c))."""
        inertia = self.inertia
        monitor, out = self.monitor, self._out
        status = self._step(ee_position, ee_quat, twist, tracked.packed, ramp,
                            (1.0 - self._ramp_from) / self.start_ramp_s, held, gain_scale,
                            self._no_inertia if inertia is None else inertia, inertia is not None,
                            self._impedance, monitor.limits, monitor.state, monitor.errors, out)
        if status != kernel.OK:
            raise NudgebotError("CompliantController.command: expected finite twists (6,)")
        c, c_trans, c_rot, g_trans, g_rot = out[kernel.OUT_C:].tolist()
        return self._wrench, self._desired, Confidence(c, c_trans, c_rot), g_trans, g_rot
