"""The simulated iiwa's posture and joint-limit terms of the command, refreshed at their own slow rates.

- ``τ_null = n nᵀ (−K_p (q − q_home) − K_d q̇)``: a weak posture spring/damper
  in the arm's one-dimensional self-motion (elbow) null space, so the elbow
  does not drift after pushes. ``n`` is J's unit null vector (signed 6×6
  minors; ``n nᵀ = I − J⁺J``), so ``J⁺ᵀ τ_null = 0``: no wrench at the EE
  (:func:`nudgebot.robot.posture.null_space_torque`). Refreshed every
  ``null_space_period_steps`` (40 ms) and held in between — one refresh (seven
  6×6 determinants, on cold caches) costs as much as a dozen control ticks, and
  the elbow is slow; zero near singularities (manipulability < 1e-4).
- ``τ_limit = K_lim (clip(q, lo + margin, hi − margin) − q)``: a spring out of
  the last ``limit_margin_rad`` before each limit (K_lim: half the joint's
  torque limit per margin), computed only while a joint is near its margin
  (checked every 20 ms with a band no joint under 4 rad/s crosses between
  checks; KUKA rates the iiwa 14's fastest joints at 135°/s = 2.4 rad/s).
  MuJoCo's joint limits (stiffened in the MJCF) back it up. Plus the resistance
  η9 (:mod:`nudgebot.robot.limits`) to ``Jᵀ w + τ_null`` driving a joint deeper in.
"""

from __future__ import annotations

import numpy as np

from nudgebot.errors import NudgebotError
from nudgebot.robot import limits
from nudgebot.robot.posture import null_space_torque

__all__ = ["LIMIT_CHECK_STEPS", "JointTerms"]

BAND_SPEED_RAD_S = 4.0  # joint speed the near-limit band is sized for
LIMIT_CHECK_STEPS = 20  # physics steps between near-limit checks


class JointTerms:
    """State: τ_null (7,) N·m (``tau_null``, a view the caller gives: the command's compiled torques read it),
    the joints near a limit at the last check, and the step counts at which the check and τ_null fall due.

    lo, hi (7,) rad the joint limits; home (7,) rad; stiffness N·m/rad, damping N·m·s/rad (null space
    only); margin_rad; resistance: η9 in [0, 1]; tau_max (7,) N·m; dt s; null_space_period_steps. Checked
    here, named as the arm's settings (:class:`~nudgebot.robot.iiwa.arm.MujocoRobot`)."""

    def __init__(self, lo: np.ndarray, hi: np.ndarray, home: np.ndarray, stiffness: float, damping: float,
                 margin_rad: float, resistance: float, tau_max: np.ndarray, dt: float, null_space_period_steps: int,
                 tau_null: np.ndarray) -> None:
        if not (stiffness >= 0.0 and damping >= 0.0):
            raise NudgebotError("posture_stiffness and posture_damping must be ≥ 0 (N·m/rad, N·m·s/rad)")
        if null_space_period_steps < 1:
            raise NudgebotError(f"null_space_period_steps must be ≥ 1, got {null_space_period_steps}")
        if not 0.0 < margin_rad < 0.5:
            raise NudgebotError(f"limit_margin_rad must be in (0, 0.5) rad, got {margin_rad}")
        self._keep = limits.check_limit_resistance("MujocoRobot", resistance)
        self._margin = float(margin_rad)
        self._kp, self._kd = float(stiffness), float(damping)
        self._ns_period = int(null_space_period_steps)
        self._home_list = home.tolist()
        lo_soft, hi_soft = lo + margin_rad, hi - margin_rad  # (7,) rad
        k_lim = 0.5 * tau_max / margin_rad  # (7,) N·m/rad
        # as floats: the limit torque is computed per joint, for the joints near a limit
        self._soft_lists = (lo_soft.tolist(), hi_soft.tolist(), k_lim.tolist())
        # Near-limit band: 4 rad/s (1.7 × the fastest rated joint speed) × the check period, so no
        # joint can enter the margin unseen between two checks.
        band = margin_rad + BAND_SPEED_RAD_S * LIMIT_CHECK_STEPS * dt
        self._lo_band_list, self._hi_band_list = (lo + band).tolist(), (hi - band).tolist()
        self.tau_null = tau_null
        self.tau_lim = np.zeros(7)  # (7,) N·m, while near a limit
        self.near_joints: list[int] = []  # joints in the near-limit band at the last check (none: skip τ_limit)
        self.check_due = 0  # step count of the next near-limit check
        self._null_due = 0  # ... and of the next τ_null refresh

    def restart(self, steps: int, clear: bool = False) -> None:
        """Both terms due again at step count ``steps`` (a new q); ``clear``: τ_null zero meanwhile."""
        self.check_due = self._null_due = steps
        if clear:
            self.tau_null[:] = 0.0

    def refresh(self, steps: int, q: np.ndarray, qd: np.ndarray, jacobian: np.ndarray, with_null_space: bool) -> None:
        """The near-limit check (50 Hz) and, when due (and wanted), τ_null; q (7,) rad, qd (7,) rad/s,
        jacobian (6, 7) world of the current state, ``steps`` the physics steps so far."""
        self.check_due = steps + LIMIT_CHECK_STEPS
        self.near_joints = limits.joints_outside(q.tolist(), self._lo_band_list, self._hi_band_list)
        if with_null_space and steps >= self._null_due:
            self._null_due = steps + self._ns_period
            tau = null_space_torque(jacobian, q.tolist(), qd.tolist(), self._home_list, self._kp, self._kd)
            self.tau_null[:] = 0.0 if tau is None else tau

    def limit_torque(self, q: np.ndarray, command: np.ndarray | None = None) -> np.ndarray:
        """τ_limit (7,) N·m into ``tau_lim``, for the joints in the band at the last check only: the band
        keeps every other joint out of its margin. With ``command`` (7,) N·m, its resistance is added."""
        joints, (lo_soft, hi_soft, k_lim) = self.near_joints, self._soft_lists
        tau = limits.soft_limit_torque(q, joints, lo_soft, hi_soft, k_lim, out=self.tau_lim)
        return tau if command is None else limits.add_resistance(command, q, joints, lo_soft, hi_soft, self._margin,
                                                                 self._keep, tau)
