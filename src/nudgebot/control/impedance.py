"""The confidence-based variable-impedance law (paper §II-B).

Control law (damping only)::

    D(c) = D_low + c (D_high − D_low)          (paper table: 1…85, 1…13)
    wrench = −c D(c) (ẋ − ẋ_d) − (1 − c) D_rest ẋ [+ c Λ ẍ_d],   saturated to force / torque limits
    τ = Jᵀ wrench

The confidences c come from :mod:`nudgebot.control.confidence`. The bracketed term is an
optional feed-forward of the DS's own acceleration (:mod:`nudgebot.control.feedforward`),
which the session adds when the arm reports its inertia: with it free motion tracks ẋ_d
instead of lagging behind it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from nudgebot._checks import check_positive
from nudgebot.control.confidence import Confidence
from nudgebot.errors import NudgebotError
from nudgebot.geometry import bounded3, norm3


@dataclass(frozen=True)
class ImpedanceConfig:
    """Damping gains (paper table) and saturation limits of the wrench.

    damping_*: N·s/m (translation) and N·m·s/rad (rotation) at c = 0 (low) and c = 1 (high);
    rest_damping_*: viscous damping of the absolute velocity, faded in as c falls, so a robot let
    go at c ≈ 0 comes to rest instead of coasting (the paper's law alone is exactly zero there);
    max_force_n, max_torque_nm: norms the commanded force / torque are scaled down to;
    gain_scale: multiplies D (co-carry uses a low value: follow the human's lead).
    """

    damping_trans_low: float = 1.0
    damping_trans_high: float = 85.0
    damping_rot_low: float = 1.0
    damping_rot_high: float = 13.0
    rest_damping_trans: float = 10.0
    rest_damping_rot: float = 1.0
    max_force_n: float = 60.0
    max_torque_nm: float = 10.0

    def __post_init__(self) -> None:
        if not (self.rest_damping_trans >= 0 and self.rest_damping_rot >= 0):
            raise NudgebotError("ImpedanceConfig: expected rest damping >= 0 (N·s/m, N·m·s/rad)")
        check_positive("ImpedanceConfig", damping_trans_low=self.damping_trans_low,
                        damping_trans_high=self.damping_trans_high, damping_rot_low=self.damping_rot_low,
                        damping_rot_high=self.damping_rot_high, max_force_n=self.max_force_n,
                        max_torque_nm=self.max_torque_nm)
        if self.damping_trans_low > self.damping_trans_high or self.damping_rot_low > self.damping_rot_high:
            raise NudgebotError("ImpedanceConfig: expected damping low <= high for translation and rotation")


class WrenchCommand(NamedTuple):
    wrench: np.ndarray     # (6,) [N, N·m] world, after saturation
    gains: np.ndarray      # (6,) effective damping c·D(c), [N·s/m ×3, N·m·s/rad ×3]
    saturated: bool        # True if force or torque was scaled down


def damping(c_trans: float, c_rot: float, config: ImpedanceConfig) -> tuple[float, float]:
    """D(c) of each block, (N·s/m, N·m·s/rad): linear from the low to the high gains."""
    return (config.damping_trans_low + c_trans * (config.damping_trans_high - config.damping_trans_low),
            config.damping_rot_low + c_rot * (config.damping_rot_high - config.damping_rot_low))


def damping_gains(c_trans: float, c_rot: float, config: ImpedanceConfig) -> np.ndarray:
    """D(c) (6,) [N·s/m ×3, N·m·s/rad ×3]."""
    d_trans, d_rot = damping(c_trans, c_rot, config)
    return np.array([d_trans, d_trans, d_trans, d_rot, d_rot, d_rot])


def impedance_wrench(twist: np.ndarray, twist_desired: np.ndarray, confidence: Confidence,
                     config: ImpedanceConfig, gain_scale: float = 1.0,
                     feedforward: np.ndarray | None = None) -> WrenchCommand:
    """wrench = −c D(c) (ẋ − ẋ_d) − (1 − c) D_rest ẋ + feedforward, saturated.

    twist, twist_desired: (6,) [m/s, rad/s] world. The first term is the paper's law; the
    second is a faint viscosity that only matters when c is low (see ImpedanceConfig);
    feedforward: (6,) [N, N·m] world, added before saturation (nudgebot.control.feedforward).
    """
    c_trans, c_rot = confidence.trans, confidence.rot
    d_trans, d_rot = damping(c_trans, c_rot, config)
    g_trans, g_rot = gain_scale * c_trans * d_trans, gain_scale * c_rot * d_rot
    gains = np.array((g_trans, g_trans, g_trans, g_rot, g_rot, g_rot))
    r_trans, r_rot = (1.0 - c_trans) * config.rest_damping_trans, (1.0 - c_rot) * config.rest_damping_rot
    raw = gains * (twist_desired - twist) - np.array((r_trans, r_trans, r_trans, r_rot, r_rot, r_rot)) * twist
    if feedforward is not None:
        raw = raw + np.asarray(feedforward, dtype=float)
    force, torque = raw[:3].tolist(), raw[3:].tolist()
    force_clipped = norm3(*force) > config.max_force_n
    torque_clipped = norm3(*torque) > config.max_torque_nm
    if not (force_clipped or torque_clipped):
        return WrenchCommand(raw, gains, False)
    wrench = np.array(bounded3(force, config.max_force_n) + bounded3(torque, config.max_torque_nm))
    return WrenchCommand(wrench, gains, True)


def wrench_to_joint_torques(jacobian: np.ndarray, wrench: np.ndarray) -> np.ndarray:
    """τ = Jᵀ wrench. jacobian: (6, n) world [linear; angular] at the EE; wrench (6,) -> (n,) N·m."""
    return jacobian.T @ wrench
