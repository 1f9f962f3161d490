"""The Franka FR3's datasheet limits, the friction its joints may have before calibration, and how
:class:`nudgebot.robot.franka.arm.FrankaRobot` drives the arm (:class:`FrankaConfig`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from nudgebot._checks import check_nonnegative, positive_fields
from nudgebot.errors import NudgebotError
from nudgebot.robot.franka.realtime import REALTIME_MODES, RealtimeMode
from nudgebot.robot.friction import JointFriction
from nudgebot.robot.limits import JOINT_LIMIT_RESISTANCE, check_limit_resistance
from nudgebot.robot.momentum_observer import MomentumObserverConfig

__all__ = ["CONTROL_PERIOD_S", "FR3_FRICTION_PRIOR", "FR3_JOINT_LOWER_RAD", "FR3_JOINT_SPEED_RAD_S",
           "FR3_JOINT_UPPER_RAD", "FR3_TORQUE_LIMITS_NM", "MAX_TORQUE_RATE_NM_S", "FrankaConfig"]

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
    turning half a revolution (twists, wrenches and the EE point are unaffected). realtime: the
    control loop's thread under ``SCHED_FIFO`` at ``realtime_priority`` (1–99), as libfranka's
    ``RealtimeConfig::kEnforce`` runs its own: ``"prefer"`` (where the OS refuses, a one-line
    ``RealtimeWarning`` and an ordinary thread), ``"enforce"`` (an error instead) or ``"off"``.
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
    realtime: RealtimeMode = "prefer"
    realtime_priority: int = 80  # below the kernel's own per-CPU real-time threads (99)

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
        if self.realtime not in REALTIME_MODES:
            raise NudgebotError(f"FrankaConfig.realtime: expected one of {', '.join(REALTIME_MODES)}, "
                                f"got {self.realtime!r}")
        if not (isinstance(self.realtime_priority, int) and 1 <= self.realtime_priority <= 99):
            raise NudgebotError(f"FrankaConfig.realtime_priority: expected an integer in 1..99 (SCHED_FIFO), "
                                f"got {self.realtime_priority!r}")
        if not isinstance(self.observer, MomentumObserverConfig):
            raise NudgebotError(f"FrankaConfig.observer: expected a MomentumObserverConfig, got "
                                f"{type(self.observer).__name__}")
