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
from typing import NamedTuple, Sequence

import numpy as np

from nudgebot._checks import check_positive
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
    vx, vy, vz = velocity.tolist()
    dx, dy, dz = desired.tolist()
    return _segment_error(vx, vy, vz, dx, dy, dz)


def _segment_error(vx: float, vy: float, vz: float, dx: float, dy: float, dz: float) -> float:
    """:func:`segment_error` on plain floats."""
    speed_sq = dx * dx + dy * dy + dz * dz
    if speed_sq == 0.0:
        along = 0.0
    else:  # clip to [0, 1], as min(max(·, 0), 1) but without the builtins' call overhead (1 kHz)
        along = (vx * dx + vy * dy + vz * dz) / speed_sq
        along = 0.0 if 0.0 > along else along
        along = 1.0 if 1.0 < along else along
    ex, ey, ez = vx - along * dx, vy - along * dy, vz - along * dz
    return math.sqrt(ex * ex + ey * ey + ez * ez)


def confidence_target(mean_error: float, error_ref: float, tolerance: float = 0.0) -> float:
    """1 − clip((mean_error − tolerance) / error_ref, 0, 1): the window's unconstrained confidence."""
    return 1.0 - min(max((mean_error - tolerance) / error_ref, 0.0), 1.0)


def rate_limited(previous: float, target: float, ascent_rate_per_s: float, dt_s: float) -> float:
    """Follow ``target`` downward at once, upward at most ``ascent_rate_per_s``·dt."""
    return min(target, previous + ascent_rate_per_s * dt_s)


class ConfidenceMonitor:
    """Windowed tracking-error mean (O(1) per step, ring buffer) and rate-limited confidence.

    One instance per controller; ``update`` is called at the control rate with
    the measured and desired twists. Plain floats and lists inside: at 1 kHz the
    per-call overhead of numpy on 3-vectors would dominate.
    """

    def __init__(self, config: ConfidenceConfig, dt_s: float) -> None:
        check_positive("ConfidenceMonitor", dt_s=dt_s)
        self.config = config
        self.dt_s = float(dt_s)
        self._size = max(1, int(round(config.window_s / dt_s)))
        # (tolerance, error_ref, ascent per step) for translation and rotation
        self._limits = ((config.tolerance_trans_m_s, config.error_ref_trans_m_s,
                         config.ascent_rate_trans_per_s * self.dt_s),
                        (config.tolerance_rot_rad_s, config.error_ref_rot_rad_s,
                         config.ascent_rate_rot_per_s * self.dt_s))
        self.reset()

    def reset(self, value: float = 1.0, settle: bool = False) -> None:
        """Start confident (a new action) with an empty error window.

        ``settle``: c stays 1 and the window empty until the arm tracks its DS again (this sample's
        errors within the tolerances), someone touches it (``held``), or ``settle_max_s`` has passed —
        for an action that goes on after a disturbance that meant nothing (a bump): scored on the
        window, the disturbance's aftermath would take c to 0, the gains with it, and the arm, barely
        damped, would keep the motion the bump gave it.
        """
        self._settle_steps = int(round(self.config.settle_max_s / self.dt_s)) if settle else 0
        self._trans_errors = [0.0] * self._size  # m/s
        self._rot_errors = [0.0] * self._size    # rad/s
        self._trans_sum = self._rot_sum = 0.0
        self._head = 0
        self._trans = self._rot = float(value)
        self.last_error = (0.0, 0.0)  # (m/s, rad/s) of the latest sample

    @property
    def confidence(self) -> Confidence:
        return Confidence(min(self._trans, self._rot), self._trans, self._rot)

    @property
    def mean_error(self) -> tuple[float, float]:
        """(m/s, rad/s) mean tracking error over the window (it starts as zeros)."""
        return self._trans_sum / self._size, self._rot_sum / self._size

    def update(self, twist: np.ndarray, twist_desired: np.ndarray, held: bool = False) -> Confidence:
        """Push one sample — measured and desired twist (6,) [m/s, rad/s] world — and return
        the new confidence.

        The error is the distance to the segment [0, ẋ_d]: a robot that is merely slower
        than asked (at rest at c = 0, say) is not in disagreement. ``held``: someone is in
        contact, so slower than asked *is* disagreement (a person holding the arm back);
        the error is then the full ‖ẋ − ẋ_d‖.
        """
        return self.update_scalar(twist.tolist(), twist_desired.tolist(), held)

    def update_scalar(self, twist: Sequence[float], twist_desired: Sequence[float], held: bool = False) -> Confidence:
        """:meth:`update` on plain floats (6 each, same units and frame): the 1 kHz path."""
        vx, vy, vz, wx, wy, wz = twist
        dvx, dvy, dvz, dwx, dwy, dwz = twist_desired
        if held:
            trans_error = math.dist((vx, vy, vz), (dvx, dvy, dvz))
            rot_error = math.dist((wx, wy, wz), (dwx, dwy, dwz))
        else:
            trans_error = _segment_error(vx, vy, vz, dvx, dvy, dvz)
            rot_error = _segment_error(wx, wy, wz, dwx, dwy, dwz)
        if not (math.isfinite(trans_error) and math.isfinite(rot_error)):
            raise NudgebotError("ConfidenceMonitor.update: expected finite twists (6,)")
        if self._settle_steps:  # after a settling reset (rare): confident, the window untouched
            (tol_t, _, _), (tol_r, _, _) = self._limits
            self._settle_steps = 0 if (held or (trans_error <= tol_t and rot_error <= tol_r)) else (
                self._settle_steps - 1)
            if self._settle_steps:
                self.last_error = (trans_error, rot_error)
                return Confidence(1.0, 1.0, 1.0)
        head = self._head
        size = self._size
        self._trans_sum = trans_sum = self._trans_sum + (trans_error - self._trans_errors[head])
        self._rot_sum = rot_sum = self._rot_sum + (rot_error - self._rot_errors[head])
        self._trans_errors[head] = trans_error
        self._rot_errors[head] = rot_error
        self._head = head + 1 if head + 1 < size else 0
        # rate_limited(c, confidence_target(mean, ref, tol), rate, dt), inlined with conditional
        # expressions in place of min/max (same results, without the builtins' call overhead at 1 kHz)
        (tol_t, ref_t, up_t), (tol_r, ref_r, up_r) = self._limits
        x = (trans_sum / size - tol_t) / ref_t
        x = 0.0 if 0.0 > x else x
        target, rising = 1.0 - (1.0 if 1.0 < x else x), self._trans + up_t
        c_trans = rising if rising < target else target
        x = (rot_sum / size - tol_r) / ref_r
        x = 0.0 if 0.0 > x else x
        target, rising = 1.0 - (1.0 if 1.0 < x else x), self._rot + up_r
        c_rot = rising if rising < target else target
        self._trans, self._rot = c_trans, c_rot
        self.last_error = (trans_error, rot_error)
        return Confidence(c_rot if c_rot < c_trans else c_trans, c_trans, c_rot)
