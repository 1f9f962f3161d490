"""The torque shaping that keeps an FR3 command inside the arm's limits (:mod:`.config`): pure functions on plain floats (7 joints: cheaper than numpy calls on 7 numbers at 1 kHz).

Every command :class:`nudgebot.robot.franka.FrankaRobot` sends passes, in order::

    w  ← saturate_wrench(w)                      force ≤ max_force_n, moment ≤ max_moment_nm
    τ  = Jᵀ w + τ_null                           (τ_null: weak posture term in J's null space)
    τ += limit_torques(τ, q, q̇)                  the resistance η9 to τ driving a joint deeper into the
                                                 last margin before its limit, springs out of that margin,
                                                 dampers above a fraction of each joint's speed limit
    τ  ← clip(τ, ±τ_max)                         the FR3's joint torque limits
    τ  ← limit_rate(τ, τ_previous)               libfranka's kMaxTorqueRate, 1000 N·m/s

No gravity term: the FR3 adds its own gravity compensation to the commanded torque.
"""

from __future__ import annotations

from typing import NamedTuple, Sequence

from nudgebot.geometry import bounded3
from nudgebot.robot.franka.config import (
    FR3_JOINT_LOWER_RAD,
    FR3_JOINT_SPEED_RAD_S,
    FR3_JOINT_UPPER_RAD,
    FR3_TORQUE_LIMITS_NM,
    FrankaConfig,
)
from nudgebot.robot.limits import resistance_torque

__all__ = ["LimitBands", "limit_rate", "limit_torques", "saturate_wrench"]


class LimitBands(NamedTuple):
    """The per-joint numbers :func:`limit_torques` needs, 7-float lists."""

    lower_soft_rad: list[float]  # the spring band starts here ...
    upper_soft_rad: list[float]  # ... and here
    limit_stiffness_nm_rad: list[float]
    speed_soft_rad_s: list[float]  # the damper acts above this speed
    speed_damping_nms_rad: list[float]
    torque_limit_nm: list[float]
    margin_rad: float  # width of the spring band
    limit_resistance: float  # η9

    @classmethod
    def of(cls, config: FrankaConfig) -> "LimitBands":
        margin = config.limit_margin_rad
        return cls([lo + margin for lo in FR3_JOINT_LOWER_RAD], [hi - margin for hi in FR3_JOINT_UPPER_RAD],
                   [config.limit_torque_fraction * t / margin for t in FR3_TORQUE_LIMITS_NM],
                   [config.speed_fraction * v for v in FR3_JOINT_SPEED_RAD_S],
                   [config.speed_damping_fraction * t for t in FR3_TORQUE_LIMITS_NM], list(FR3_TORQUE_LIMITS_NM),
                   margin, config.limit_resistance)


def saturate_wrench(wrench: Sequence[float], max_force_n: float, max_moment_nm: float) -> list[float]:
    """The wrench (6 floats [f N, m N·m]) with its force and its moment each scaled down to the limit
    if longer (the direction kept): the robot's own bound, whatever the controller sent."""
    return [*bounded3(wrench[:3], max_force_n), *bounded3(wrench[3:], max_moment_nm)]


def limit_torques(tau: list[float], q: Sequence[float], qd: Sequence[float], bands: LimitBands) -> bool:
    """Resist the part of ``tau`` (7 floats N·m, in place) that drives a joint deeper into its spring band
    (η9), add the joint-limit springs and speed dampers, then clip it to the torque limits. q rad, qd
    rad/s (7 floats each). Returns whether any torque was clipped."""
    lo_soft, hi_soft, k_limit, speed_soft, k_speed, tau_max, margin, keep = bands
    clipped = False
    for j in range(7):
        t = tau[j]
        qj = q[j]
        if qj < lo_soft[j]:
            t += resistance_torque(t, qj, lo_soft[j], hi_soft[j], margin, keep) + k_limit[j] * (lo_soft[j] - qj)
        elif qj > hi_soft[j]:
            t += resistance_torque(t, qj, lo_soft[j], hi_soft[j], margin, keep) + k_limit[j] * (hi_soft[j] - qj)
        v = qd[j]
        if v > speed_soft[j]:
            t -= k_speed[j] * (v - speed_soft[j])
        elif v < -speed_soft[j]:
            t -= k_speed[j] * (v + speed_soft[j])
        if t > tau_max[j]:
            t, clipped = tau_max[j], True
        elif t < -tau_max[j]:
            t, clipped = -tau_max[j], True
        tau[j] = t
    return clipped


def limit_rate(tau: list[float], previous: Sequence[float], max_step_nm: float) -> bool:
    """libfranka's ``limitRate`` for torques: each of ``tau`` (7 floats N·m, in place) moved at most
    ``max_step_nm`` (the rate limit × the period) from ``previous``. Returns whether any was limited."""
    limited = False
    for j in range(7):
        p = previous[j]
        t = tau[j]
        if t > p + max_step_nm:
            tau[j], limited = p + max_step_nm, True
        elif t < p - max_step_nm:
            tau[j], limited = p - max_step_nm, True
    return limited
