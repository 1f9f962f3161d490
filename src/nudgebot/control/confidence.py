"""Confidence: how well the arm follows its DS, per block, in [0, 1] (paper §II-B).

Confidence, as docs/design.md fixes the paper's sign slip::

    c_p = 1 − clip((mean over the last T s of e(v, v_d) − e_tol_p) / e_ref_p, 0, 1)
    c_o = 1 − clip((mean over the last T s of e(ω, ω_d) − e_tol_o) / e_ref_o, 0, 1)

each allowed to rise no faster than its ascent rate (paper table: 0.41 and
0.49 per second) so the robot never snaps back stiff; it may fall at once.

The tracking error ``e(ẋ, ẋ_d)`` is the distance from ``ẋ`` to the segment
between rest and ``ẋ_d`` in velocity space, not ``‖ẋ − ẋ_d‖``: a robot that is
merely slower than asked (accelerating from rest, or held back by its own
lowered gains) is not being corrected. With plain ``‖ẋ − ẋ_d‖`` a robot left
still at c = 0 after a push would see an error of ``‖ẋ_d‖`` forever, keep
c = 0 and so zero gains, and never move again. Moving sideways, backwards or
faster than asked all count in full. The tolerance ``e_tol`` is the error a
damping-only controller shows in ordinary tracking (the arm's anisotropic
inertia turns a commanded force slightly sideways): without it c hovers just
under 1, r = 1 − c never reaches 0, and the few particles replenished every
update pull the belief off the planned action.
The scalar confidence ``c = min(c_p, c_o)`` drives the belief (resample rate
``r = 1 − c``); each block of the wrench uses its own confidence
(:mod:`nudgebot.control.impedance`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from nudgebot._checks import check_positive
from nudgebot.control import kernel
from nudgebot.errors import NudgebotError


@dataclass(frozen=True)
class ConfidenceConfig:
    """window_s: T, seconds of tracking error averaged; tolerance_*: mean error that normal
    tracking shows and that does not lower c (m/s, rad/s); error_ref_*: the mean error beyond
    the tolerance at which c reaches 0; ascent_rate_*: fastest rise of c, 1/s (paper table);
    settle_max_s: longest a settling reset (:meth:`ConfidenceMonitor.reset`) holds c at 1, s."""

    window_s: float = 0.3
    tolerance_trans_m_s: float = 0.02
    tolerance_rot_rad_s: float = 0.08
    error_ref_trans_m_s: float = 0.05
    error_ref_rot_rad_s: float = 0.3
    ascent_rate_trans_per_s: float = 0.41
    ascent_rate_rot_per_s: float = 0.49
    settle_max_s: float = 1.0

    def __post_init__(self) -> None:
        if not (self.tolerance_trans_m_s >= 0 and self.tolerance_rot_rad_s >= 0):
            raise NudgebotError("ConfidenceConfig: expected tolerances >= 0 (m/s, rad/s)")
        check_positive("ConfidenceConfig", window_s=self.window_s,
                        error_ref_trans_m_s=self.error_ref_trans_m_s,
                        error_ref_rot_rad_s=self.error_ref_rot_rad_s,
                        ascent_rate_trans_per_s=self.ascent_rate_trans_per_s,
                        ascent_rate_rot_per_s=self.ascent_rate_rot_per_s, settle_max_s=self.settle_max_s)


class Confidence(NamedTuple):
    value: float        # c = min(trans, rot), in [0, 1]
    trans: float        # c_p
    rot: float          # c_o


def segment_error(velocity: np.ndarray, desired: np.ndarray) -> float:
    """Distance (same unit) from ``velocity`` (3,) to the segment [0, ``desired``] (3,)."""
    velocity, desired = np.asarray(velocity, dtype=float), np.asarray(desired, dtype=float)
    speed_sq = float(desired @ desired)
    along = 0.0 if speed_sq == 0.0 else min(max(float(velocity @ desired) / speed_sq, 0.0), 1.0)
    return float(np.linalg.norm(velocity - along * desired))


def confidence_target(mean_error: float, error_ref: float, tolerance: float = 0.0) -> float:
    """1 − clip((mean_error − tolerance) / error_ref, 0, 1): the window's unconstrained confidence."""
    return 1.0 - min(max((mean_error - tolerance) / error_ref, 0.0), 1.0)


def rate_limited(previous: float, target: float, ascent_rate_per_s: float, dt_s: float) -> float:
    """Follow ``target`` downward at once, upward at most ``ascent_rate_per_s``·dt."""
    return min(target, previous + ascent_rate_per_s * dt_s)


class ConfidenceMonitor:
    """Windowed tracking-error mean (O(1) per step, ring buffer) and rate-limited confidence.

    One instance per controller. Its state lives in two arrays the compiled control kernel
    (:mod:`nudgebot.control.kernel`) updates in place at the control rate; :meth:`update` is the same
    step in numpy, the reference the kernel is tested against.
    """

    def __init__(self, config: ConfidenceConfig, dt_s: float) -> None:
        check_positive("ConfidenceMonitor", dt_s=dt_s)
        self.config = config
        self.dt_s = float(dt_s)
        self._size = max(1, int(round(config.window_s / dt_s)))
        # (tolerance, error_ref, ascent per step) for translation, then rotation: the kernel's ``limits``
        self.limits = np.array([config.tolerance_trans_m_s, config.error_ref_trans_m_s,
                                config.ascent_rate_trans_per_s * self.dt_s,
                                config.tolerance_rot_rad_s, config.error_ref_rot_rad_s,
                                config.ascent_rate_rot_per_s * self.dt_s])
        self.state = np.zeros(kernel.MONITOR_SIZE)  # the kernel's ``monitor`` (nudgebot.control.kernel)
        self.errors = np.zeros((2, self._size))  # (2, W): the window's errors, m/s then rad/s
        self.reset()

    def reset(self, value: float = 1.0, settle: bool = False) -> None:
        """Start confident (a new action) with an empty error window.

        ``settle``: c stays 1 and the window empty until the arm tracks its DS again (this sample's
        errors within the tolerances), someone touches it (``held``), or ``settle_max_s`` has passed —
        for an action that goes on after a disturbance that meant nothing (a bump): scored on the
        window, the disturbance's aftermath would take c to 0, the gains with it, and the arm, barely
        damped, would keep the motion the bump gave it.
        """
        state = self.state
        state[:] = 0.0
        state[kernel.MONITOR_SETTLE] = int(round(self.config.settle_max_s / self.dt_s)) if settle else 0
        state[kernel.MONITOR_C_TRANS] = state[kernel.MONITOR_C_ROT] = float(value)
        self.errors[:] = 0.0

    @property
    def confidence(self) -> Confidence:
        c_trans, c_rot = float(self.state[kernel.MONITOR_C_TRANS]), float(self.state[kernel.MONITOR_C_ROT])
        return Confidence(min(c_trans, c_rot), c_trans, c_rot)

    @property
    def last_error(self) -> tuple[float, float]:
        """(m/s, rad/s) of the latest sample."""
        return float(self.state[kernel.MONITOR_ERROR_TRANS]), float(self.state[kernel.MONITOR_ERROR_ROT])

    @property
    def mean_error(self) -> tuple[float, float]:
        """(m/s, rad/s) mean tracking error over the window (it starts as zeros)."""
        return (float(self.state[kernel.MONITOR_TRANS_SUM]) / self._size,
                float(self.state[kernel.MONITOR_ROT_SUM]) / self._size)

    def update(self, twist: np.ndarray, twist_desired: np.ndarray, held: bool = False) -> Confidence:
        """Push one sample — measured and desired twist (6,) [m/s, rad/s] world — and return
        the new confidence.

        The error is the distance to the segment [0, ẋ_d]: a robot that is merely slower
        than asked (at rest at c = 0, say) is not in disagreement. ``held``: someone is in
        contact, so slower than asked *is* disagreement (a person holding the arm back);
        the error is then the full ‖ẋ − ẋ_d‖.
        """
        twist = np.asarray(twist, dtype=float)
        twist_desired = np.asarray(twist_desired, dtype=float)
        if held:
            trans_error = float(np.linalg.norm(twist[:3] - twist_desired[:3]))
            rot_error = float(np.linalg.norm(twist[3:] - twist_desired[3:]))
        else:
            trans_error = segment_error(twist[:3], twist_desired[:3])
            rot_error = segment_error(twist[3:], twist_desired[3:])
        if not (math.isfinite(trans_error) and math.isfinite(rot_error)):
            raise NudgebotError("ConfidenceMonitor.update: expected finite twists (6,)")
        state, errors, limits = self.state, self.errors, self.limits
        state[kernel.MONITOR_ERROR_TRANS], state[kernel.MONITOR_ERROR_ROT] = trans_error, rot_error
        if state[kernel.MONITOR_SETTLE]:  # after a settling reset (rare): confident, the window untouched
            within = trans_error <= limits[0] and rot_error <= limits[3]
            state[kernel.MONITOR_SETTLE] = 0 if (held or within) else state[kernel.MONITOR_SETTLE] - 1
            if state[kernel.MONITOR_SETTLE]:
                return Confidence(1.0, 1.0, 1.0)
        head = int(state[kernel.MONITOR_HEAD])
        sample = np.array([trans_error, rot_error])
        sums = state[[kernel.MONITOR_TRANS_SUM, kernel.MONITOR_ROT_SUM]] + (sample - errors[:, head])
        state[kernel.MONITOR_TRANS_SUM], state[kernel.MONITOR_ROT_SUM] = sums
        errors[:, head] = sample
        state[kernel.MONITOR_HEAD] = (head + 1) % self._size
        means = sums / self._size
        c_trans = rate_limited(float(state[kernel.MONITOR_C_TRANS]),
                               confidence_target(float(means[0]), limits[1], limits[0]), 1.0, float(limits[2]))
        c_rot = rate_limited(float(state[kernel.MONITOR_C_ROT]),
                             confidence_target(float(means[1]), limits[4], limits[3]), 1.0, float(limits[5]))
        state[kernel.MONITOR_C_TRANS], state[kernel.MONITOR_C_ROT] = c_trans, c_rot
        return Confidence(min(c_trans, c_rot), c_trans, c_rot)
