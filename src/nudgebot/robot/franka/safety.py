"""The Franka FR3's limits and the adapter's configuration, and the torque shaping that keeps a command
inside them: pure functions on plain floats (7 joints: cheaper than numpy calls on 7 numbers at 1 kHz).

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

import math
from dataclasses import dataclass, field
from typing import NamedTuple, Sequence

from nudgebot._checks import check_nonnegative, positive_fields
from nudgebot.errors import NudgebotError
from nudgebot.geometry import bounded3
from nudgebot.robot.friction import JointFriction
from nudgebot.robot.limits import JOINT_LIMIT_RESISTANCE, check_limit_resistance, resistance_torque
from nudgebot.robot.momentum_observer import MomentumObserverConfig

__all__ = ["FR3_FRICTION_PRIOR", "FR3_JOINT_LOWER_RAD", "FR3_JOINT_UPPER_RAD", "FR3_JOINT_SPEED_RAD_S", "FR3_TORQUE_LIMITS_NM",
           "MAX_TORQUE_RATE_NM_S", "FrankaConfig", "LimitBands", "limit_rate", "limit_torques", "saturate_wrench"]

# The FR3's datasheet limits, joints 1..7.
FR3_JOINT_LOWER_RAD = (-2.7437, -1.7837, -2.9007, -3.0421, -2.8065, 0.5445, -3.0159)
FR3_JOINT_UPPER_RAD = (2.7437, 1.7837, 2.9007, -0.1518, 2.8065, 4.5169, 3.0159)
FR3_JOINT_SPEED_RAD_S = (2.62, 2.62, 2.62, 2.62, 5.26, 4.18, 5.26)
FR3_TORQUE_LIMITS_NM = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
# libfranka's franka::kMaxTorqueRate (rate_limiting.h): 1000 N·m/s less its kLimitEps margin. pylibfranka's
# torque control (start_torque_control / writeOnce) applies no rate limiter, so the adapter applies this one.
MAX_TORQUE_RATE_NM_S = 1000.0 - 1e-3
CONTROL_PERIOD_S = 0.001  # libfranka's kDeltaT: the FR3 sends one state per millisecond

# The friction an FR3's joints may have before it is identified on the arm (`nudgebot calibrate`): Coulomb
# friction up to twice the larger of Gaz et al.'s identified Panda values and franky-sim's joint
# frictionloss, no viscous term assumed (docs/real-arms.md "Contact on an imperfect model").
FR3_FRICTION_PRIOR = JointFriction(coulomb_nm=(0.6, 0.9, 0.7, 1.3, 0.9, 0.35, 0.6), viscous_nms_rad=(0.0,) * 7,
                                   margin_nm=(0.3,) * 7, spread=1.0, sticking_rad_s=0.02,
                                   source="prior (not identified on this arm)")

_PERSON_THRESHOLDS_NM = (100.0,) * 7
_PERSON_THRESHOLDS_N = (100.0,) * 6


@dataclass(frozen=True)
class FrankaConfig:
    """How :class:`nudgebot.robot.franka.FrankaRobot` drives the arm.

    collision_torque_nm (7,) / collision_force_n (6,) [N, N·m]: libfranka's collision thresholds
    (lower = upper), high enough that a person's push is not a collision reflex. max_force_n,
    max_moment_nm: the wrench saturation. posture_stiffness (N·m/rad) and posture_damping
    (N·m·s/rad): the null-space posture term toward ``posture_q`` (7,) rad (None: the joints at
    connect), refreshed every ``posture_period_cycles``. limit_margin_rad: width of the spring band
    before each joint limit, of stiffness ``limit_torque_fraction`` × τ_max per margin.
    limit_resistance (η9, in [0, 1]): of a commanded torque driving a joint deeper into that band,
    the fraction left at the limit (1: no resistance; nudgebot.robot.limits.resistance_torque).
    speed_fraction: above this fraction of a joint's speed limit, a damper of
    ``speed_damping_fraction`` × τ_max per rad/s of excess speed. max_torque_rate_nm_s: per joint.
    observer: the momentum observer's configuration (used while the arm reports no external
    wrench of its own). friction: the joints' friction band (nudgebot.robot.friction), taken out of the
    observer's residual: the prior FR3_FRICTION_PRIOR until ``nudgebot calibrate`` identifies the arm's. compute_budget_s: a cycle whose compute (state in → command out) takes
    longer counts as slow. tool_yaw_rad: the end-effector frame nudgebot reads is ``O_T_EE`` turned
    by this angle about its own z axis; π makes the FR3's ready pose (hand down, fingers along the
    base's y axis) the actions' "pointing down" orientation, which joint 7 then reaches without
    turning half a revolution (twists, wrenches and the EE point are unaffected).
    """

    collision_torque_nm: tuple[float, ...] = _PERSON_THRESHOLDS_NM
    collision_force_n: tuple[float, ...] = _PERSON_THRESHOLDS_N
    max_force_n: float = 60.0
    max_moment_nm: float = 10.0
    posture_stiffness: float = 10.0
    posture_damping: float = 2.0
    posture_q: tuple[float, ...] | None = None
    posture_period_cycles: int = 40
    limit_margin_rad: float = 0.15
    limit_torque_fraction: float = 0.5
    limit_resistance: float = JOINT_LIMIT_RESISTANCE
    speed_fraction: float = 0.8
    speed_damping_fraction: float = 0.5
    max_torque_rate_nm_s: float = MAX_TORQUE_RATE_NM_S
    observer: MomentumObserverConfig = field(default_factory=MomentumObserverConfig)
    friction: JointFriction = FR3_FRICTION_PRIOR
    compute_budget_s: float = 0.5e-3
    tool_yaw_rad: float = math.pi

    def __post_init__(self) -> None:
        if not math.isfinite(self.tool_yaw_rad):
            raise NudgebotError(f"FrankaConfig.tool_yaw_rad: expected a finite angle in rad, got {self.tool_yaw_rad!r}")
        positive_fields(self, "max_force_n", "max_moment_nm", "limit_margin_rad", "limit_torque_fraction",
                        "speed_fraction", "speed_damping_fraction", "max_torque_rate_nm_s", "compute_budget_s")
        check_limit_resistance("FrankaConfig", self.limit_resistance)
        check_nonnegative("FrankaConfig", posture_stiffness=self.posture_stiffness,
                          posture_damping=self.posture_damping)
        for name, size in (("collision_torque_nm", 7), ("collision_force_n", 6)):
            values = getattr(self, name)
            if len(values) != size or not all(math.isfinite(v) and v > 0 for v in values):
                raise NudgebotError(f"FrankaConfig.{name}: expected {size} finite numbers > 0, got {values!r}")
        if self.posture_q is not None:
            if len(self.posture_q) != 7 or not all(lo < q < hi for q, lo, hi in
                                                   zip(self.posture_q, FR3_JOINT_LOWER_RAD, FR3_JOINT_UPPER_RAD)):
                raise NudgebotError(f"FrankaConfig.posture_q: expected 7 joint angles within the FR3's limits "
                                    f"{FR3_JOINT_LOWER_RAD} .. {FR3_JOINT_UPPER_RAD} rad, got {self.posture_q!r}")
        if not (isinstance(self.posture_period_cycles, int) and self.posture_period_cycles >= 1):
            raise NudgebotError(f"FrankaConfig.posture_period_cycles: expected an integer >= 1, "
                                f"got {self.posture_period_cycles!r}")
        if not self.limit_margin_rad < 0.3:
            raise NudgebotError(f"FrankaConfig.limit_margin_rad: expected < 0.3 rad, got {self.limit_margin_rad}")
        if not self.speed_fraction < 1.0:
            raise NudgebotError(f"FrankaConfig.speed_fraction: expected < 1, got {self.speed_fraction}")
        if not isinstance(self.friction, JointFriction) or self.friction.n_joints != 7:
            raise NudgebotError(f"FrankaConfig.friction: expected a JointFriction of 7 joints, got {self.friction!r}")
        if not isinstance(self.observer, MomentumObserverConfig):
            raise NudgebotError(f"FrankaConfig.observer: expected a MomentumObserverConfig, got "
                                f"{type(self.observer).__name__}")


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
