"""The simulated person: pushes the robot toward what they want, and reaches with a hand.

A push behaves like a person guiding an arm: they want the hand of the robot to
move toward the target pose at a comfortable speed, push (and twist, if the
wanted orientation differs) in proportion to how far the robot's motion falls
short of that — more firmly near the target, so a robot heading for another
attractor a few centimetres away meets a real force; they ramp up over a few hundred
milliseconds, never exceed their peak force, and let go once they feel the
robot heading there by itself: far from the target, its own commanded motion
points at it; near it (within ``arrived_m``), where a direction no longer tells
two attractors apart, the motion would end at the target itself (docs/design.md
"A person tells near attractors apart"). A bump is a fixed push of a given
short duration, toward the target or in a given direction.

The hand moves at a steady speed from a rest pose toward the object named by
the current waypoint, for the hand-intent filter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from nudgebot._checks import plain_floats, positive_fields
from nudgebot.errors import NudgebotError
from nudgebot.geometry import bounded3, norm3, orientation_error_floats
from nudgebot.robot.reach import why_unreachable
from nudgebot.scenario import HandWaypoint, PushRule
from nudgebot.session.interfaces import ZERO_WRENCH, PushRecord
from nudgebot.sim import push_kernel
from nudgebot.task.actions import SemanticAction, Verb, attractor_pose
from nudgebot.task.scene import Scene

_TURN_DONE_RAD = math.radians(5.0)  # a wanted turn this small counts as done


def _aligned(commanded, wanted, wanted_size: float, done: float, min_speed: float, cos_limit: float) -> bool:
    """The commanded motion (3 floats) points along ``wanted`` (3 floats, norm ``wanted_size``) within
    the angle whose cosine is ``cos_limit`` at more than ``min_speed``, or nothing is wanted any more."""
    speed = norm3(*commanded)
    along = commanded[0] * wanted[0] + commanded[1] * wanted[1] + commanded[2] * wanted[2]
    return wanted_size < done or (speed > min_speed and along >= cos_limit * speed * wanted_size)


def guide_gain(distance_m: float, far_n_s_m: float, near_n_s_m: float, radius_m: float) -> float:
    """Force per m/s of shortfall (N·s/m) at ``distance_m`` from the target: ``far_n_s_m`` from
    ``radius_m`` out, rising linearly to ``near_n_s_m`` at the target (a person guides precisely there)."""
    if distance_m >= radius_m:
        return far_n_s_m
    return near_n_s_m + (far_n_s_m - near_n_s_m) * distance_m / radius_m


def destination_miss_m(commanded, to_target, rate_per_s: float) -> float:
    """How far (m) from the target a motion ``commanded`` (3 floats, m/s world) ends, read as a DS of rate
    ``rate_per_s`` (1/s) from a pose ``to_target`` (3 floats, m world) short of the target: the motion
    ``A (x − x*)`` with ``A = −rate`` ends at ``x* = x + commanded / rate``."""
    return norm3(commanded[0] / rate_per_s - to_target[0], commanded[1] / rate_per_s - to_target[1],
                 commanded[2] / rate_per_s - to_target[2])


@dataclass(frozen=True)
class HumanConfig:
    """guide_speed_m_s: the speed the person tries to move the robot at, slowing down near the target
    at approach_rate_per_s (speed per metre left, as a DS does); guide_gain_n_s_m: force per
    m/s of shortfall, rising within arrived_m to hold_gain_n_s_m at the target (:func:`guide_gain`: near
    the target the person makes the robot move as they mean, a robot bound elsewhere meets a real force);
    satisfied_*: far from the target (arrived_m or more) they let go once the robot's own commanded
    motion points at it (within the angle) and they barely need to push any more (below the force),
    for the hold time — the robot has taken over; within arrived_m, once the commanded motion, read at
    their own approach rate, would end within agree_m of the target (a robot bound for an attractor a
    few cm off keeps being held); release_s: force ramp-down time; repushes: how many times a person
    who let go pushes again when the robot then does not come to their target (heading more than
    repush_angle_deg off it, or slower than repush_speed_share of the speed they would guide it at, for
    repush_after_s, farther than arrived_m); 0: one push only; repush_firmer: each push again guides
    this many times as firmly as the one before (the guide gains scaled, the force still bounded by the
    rule's and the torque by max_torque_nm): a person not understood pushes harder; hand_*: the reaching hand."""

    guide_speed_m_s: float = 0.25
    approach_rate_per_s: float = 0.5
    guide_gain_n_s_m: float = 120.0
    guide_speed_rad_s: float = 0.4
    guide_gain_nm_s_rad: float = 8.0
    max_torque_nm: float = 3.0
    satisfied_angle_deg: float = 25.0
    satisfied_speed_m_s: float = 0.03
    satisfied_force_n: float = 3.0
    satisfied_hold_s: float = 0.25
    arrived_m: float = 0.05
    agree_m: float = 0.015
    hold_gain_n_s_m: float = 500.0
    release_s: float = 0.2
    repushes: int = 0
    repush_angle_deg: float = 35.0
    repush_speed_share: float = 0.5
    repush_after_s: float = 0.3
    repush_firmer: float = 1.0
    hand_rest_m: tuple[float, float, float] = (1.0, 0.0, 0.35)
    hand_speed_m_s: float = 0.3
    hand_height_m: float = 0.12

    def __post_init__(self) -> None:
        positive_fields(self, "guide_speed_m_s", "approach_rate_per_s", "guide_gain_n_s_m", "satisfied_hold_s",
                        "arrived_m", "agree_m", "release_s", "hand_speed_m_s", "repush_after_s",
                        "repush_speed_share")
        if not self.hold_gain_n_s_m >= self.guide_gain_n_s_m:
            raise NudgebotError(f"HumanConfig.hold_gain_n_s_m: expected at least guide_gain_n_s_m "
                                f"({self.guide_gain_n_s_m} N·s/m), got {self.hold_gain_n_s_m}")
        if self.agree_m >= self.arrived_m:
            raise NudgebotError(f"HumanConfig.agree_m: expected less than arrived_m ({self.arrived_m} m), "
                                f"got {self.agree_m} m")
        if not self.repush_firmer >= 1.0:
            raise NudgebotError(f"HumanConfig.repush_firmer: expected a factor >= 1, got {self.repush_firmer!r}")
        if isinstance(self.repushes, bool) or not isinstance(self.repushes, int) or self.repushes < 0:
            raise NudgebotError(f"HumanConfig.repushes: expected an integer >= 0, got {self.repushes!r}")


@dataclass
class _ActivePush:
    rule: PushRule
    target_m: np.ndarray            # (3,) world: where the person wants the robot's hand
    target_q: np.ndarray | None     # (4,) wxyz world: how they want it turned (None: do not twist)
    t_armed: float                  # when the triggering action started
    record: PushRecord | None = None
    satisfied_since: float | None = None
    released_at: float | None = None
    direction: np.ndarray = field(default_factory=lambda: np.zeros(3))  # bumps keep one direction
    repushes: int = 0                # pushes again after letting go, so far
    away_since: float | None = None  # since when the robot has not been coming, after they let go
    # the aim as floats and the push's start time (s): force() reads them at the control rate
    target_xyz: tuple[float, ...] = field(init=False)
    target_wxyz: tuple[float, ...] | None = field(init=False)
    t_begin: float = field(init=False)

    def __post_init__(self) -> None:
        self.target_xyz = tuple(self.target_m.tolist())
        self.target_wxyz = None if self.target_q is None else tuple(self.target_q.tolist())
        self.t_begin = self.t_armed + self.rule.after_s


class SimulatedHuman:
    """Stateful: which push is active, what it has done; where the hand is."""

    def __init__(self, pushes: tuple[PushRule, ...], hand: tuple[HandWaypoint, ...],
                 config: HumanConfig = HumanConfig()) -> None:
        self.rules = pushes
        self.waypoints = hand
        self.config = config
        self.records: list[PushRecord] = []
        self._reported: list[int] = []   # per record: 0 nothing, 1 its start, 2 its end told
        self._news = False               # a push started or ended since push_events last looked
        self._active: _ActivePush | None = None
        self._hand = tuple(float(v) for v in config.hand_rest_m)    # 3 floats, m world
        self._cos_satisfied = math.cos(math.radians(config.satisfied_angle_deg))
        self._cos_repush = math.cos(math.radians(config.repush_angle_deg))

    # -- pushes ---------------------------------------------------------------------------------------
    def on_action_started(self, action: SemanticAction, t: float, aim_of) -> None:
        """The robot started ``action`` at sim time t.

        ``aim_of(rule) -> (position (3,), quat (4,) | None)`` says where a person following
        ``rule`` wants the robot's hand (the session knows the actions' attractors).
        """
        self._finish(t)
        for rule in self.rules:
            if rule.when == action:
                self.arm(rule, t, *aim_of(rule))
                return

    def on_action_completed(self, action: SemanticAction, t: float) -> None:
        """The robot completed ``action`` (a task-following person advances here)."""
        if self._active is not None:  # that action is over: nothing left to push again for
            self._active.repushes = self.config.repushes

    def arm(self, rule: PushRule, t: float, aim_position: np.ndarray, aim_quat: np.ndarray | None) -> None:
        """Push per ``rule`` from ``t + rule.after_s`` toward the aim pose."""
        self._finish(t)
        self._active = _ActivePush(rule, np.asarray(aim_position, dtype=float),
                                   None if aim_quat is None else np.asarray(aim_quat, dtype=float), t)

    def push_events(self) -> list[tuple[str, float, dict]]:
        """Starts and ends of pushes not reported before, as (event name, sim time s, fields)."""
        if not self._news:  # the common case, at the belief rate
            return []
        self._news = False
        self._reported += [0] * (len(self.records) - len(self._reported))
        out = []
        for index, record in enumerate(self.records):
            if self._reported[index] == 0:
                out.append(("push_started", record.t_start,
                            {"to": record.target, "during": record.during, "bump": record.bump}))
                self._reported[index] = 1
            if self._reported[index] == 1 and record.t_end is not None:
                out.append(("push_ended", record.t_end, {"to": record.target,
                                                         "peak_force_n": round(record.peak_force_n, 2),
                                                         "impulse_ns": round(record.impulse_ns, 3)}))
                self._reported[index] = 2
        return out

    def quiet_until(self) -> float:
        """The sim time (s) before which :meth:`force` is ZERO_WRENCH whatever the arm does, and changes
        nothing: inf with no push armed or one over for good (a bump, or no push again left), the push's
        start if it has not begun, else −inf (a push on, or one that may begin again)."""
        push = self._active
        if push is None:
            return math.inf
        if push.record is None:
            return push.t_begin
        if push.record.t_end is not None and (push.rule.duration_s is not None
                                              or push.repushes >= self.config.repushes):
            return math.inf
        return -math.inf

    def push_kernel_state(self) -> tuple[np.ndarray, np.ndarray] | None:
        """While a push is on (begun, not ended): its ``params`` and ``state`` for
        :func:`nudgebot.sim.push_kernel.push_force` (fresh arrays; :meth:`absorb_push_state` takes the
        state back), else None."""
        push = self._active
        if push is None or push.record is None or push.record.t_end is not None:
            return None
        return push_kernel.pack(push.rule, self.config, self._cos_satisfied, _TURN_DONE_RAD, push.record,
                                push.direction, push.target_xyz, push.target_wxyz, push.satisfied_since,
                                push.released_at)

    def absorb_push_state(self, state: np.ndarray) -> None:
        """The state (4,) :func:`~nudgebot.sim.push_kernel.push_force` left after periods it ran of the push on."""
        push = self._active
        push.satisfied_since, push.released_at, push.record.peak_force_n, push.record.impulse_ns = (
            push_kernel.unpack_state(state))

    @property
    def pushing(self) -> bool:
        return self._active is not None and self._active.record is not None and self._active.record.t_end is None

    def force(self, t: float, dt: float, ee_position: np.ndarray, ee_quat: np.ndarray, ee_twist: np.ndarray,
              robot_heading: np.ndarray) -> np.ndarray:
        """Wrench (6,) [N, N·m] world the person applies at the end effector during [t, t + dt).

        ee_position (3,) m, ee_quat (4,) wxyz, ee_twist (6,) [m/s, rad/s]; robot_heading (6,):
        the robot's own commanded twist, which the person feels as where it is going (any sequence of
        6 floats: converted only while a push is on).
        """
        push = self._active
        if push is None or t < push.t_begin:
            return ZERO_WRENCH
        rule, cfg = push.rule, self.config
        if push.record is None:
            self._begin(push, t, ee_position)
        heading = robot_heading if robot_heading.__class__ is tuple else tuple(
            np.asarray(robot_heading, dtype=float).tolist())  # the session's is a tuple of floats already
        if push.record.t_end is not None:
            if rule.duration_s is not None or not self._wants_again(t, push, ee_position, heading):
                return ZERO_WRENCH
            push.repushes += 1
            self._begin(push, t, ee_position)
        elapsed = t - push.record.t_start
        # plain floats on (3,) vectors: this runs at the control rate while a push is on
        tx, ty, tz = push.target_xyz
        px, py, pz = ee_position.tolist()
        vx, vy, vz, wx, wy, wz = ee_twist.tolist()
        to_target = (tx - px, ty - py, tz - pz)  # m world
        distance = norm3(*to_target)
        torque = (0.0, 0.0, 0.0)
        if rule.duration_s is not None:  # a bump: fixed direction, fixed length
            if elapsed >= rule.duration_s:
                return self._end(t)
            ramp = min(rule.ramp_s, rule.duration_s / 3.0)
            scale = min(1.0, elapsed / ramp)
            force = tuple(d * rule.force_n * scale for d in push.direction.tolist())
        else:
            fade = min(1.0, elapsed / rule.ramp_s)
            turn = None if push.target_wxyz is None else orientation_error_floats(push.target_wxyz, ee_quat.tolist())
            inv, speed = max(distance, 1e-9), min(cfg.guide_speed_m_s, cfg.approach_rate_per_s * distance)
            wanted = (to_target[0] / inv * speed, to_target[1] / inv * speed, to_target[2] / inv * speed)  # m/s
            firmer = cfg.repush_firmer ** push.repushes if push.repushes else 1.0
            gain = firmer * guide_gain(distance, cfg.guide_gain_n_s_m, cfg.hold_gain_n_s_m, cfg.arrived_m)
            needed = (gain * (wanted[0] - vx), gain * (wanted[1] - vy), gain * (wanted[2] - vz))  # N
            effortless = norm3(*needed) < cfg.satisfied_force_n
            if push.released_at is None and self._satisfied(t, push, to_target, distance, turn,
                                                            heading, effortless):
                push.released_at = t
            if push.released_at is not None:
                fade *= 1.0 - (t - push.released_at) / cfg.release_s
                if fade <= 0.0:
                    return self._end(t)
            force = bounded3(needed, rule.force_n * fade)
            if turn is not None:
                angle = norm3(*turn)
                inv, rate = max(angle, 1e-9), min(cfg.guide_speed_rad_s, 2.0 * angle)
                gain = firmer * cfg.guide_gain_nm_s_rad
                torque = bounded3((gain * (turn[0] / inv * rate - wx), gain * (turn[1] / inv * rate - wy),
                                    gain * (turn[2] / inv * rate - wz)), cfg.max_torque_nm * fade)
        magnitude = norm3(*force)
        push.record.peak_force_n = max(push.record.peak_force_n, magnitude)
        push.record.impulse_ns += magnitude * dt
        return np.array(force + torque)

    def _begin(self, push: _ActivePush, t: float, ee_position: np.ndarray) -> None:
        """A push (or a push again) starts at t: a new record, its ramp from zero."""
        rule = push.rule
        push.record = PushRecord(rule.to, rule.when.text, rule.duration_s is not None, t)
        push.satisfied_since = push.released_at = push.away_since = None
        self.records.append(push.record)
        self._news = True
        if rule.direction is not None:  # a bump in a given direction, whatever the target
            push.direction = np.array(rule.direction, dtype=float)
        else:
            offset = push.target_m - ee_position
            push.direction = offset / max(norm3(*offset.tolist()), 1e-9)

    def _wants_again(self, t: float, push: _ActivePush, ee_position: np.ndarray, heading) -> bool:
        """After letting go: the robot has not come toward the target for ``repush_after_s`` (its commanded
        motion, 6 floats, more than ``repush_angle_deg`` off it, or slower than ``repush_speed_share`` of
        the speed the person would guide it at: stopping short; within ``arrived_m``, bound for a point
        more than ``agree_m`` from it), and the person has pushes left."""
        cfg = self.config
        if push.repushes >= cfg.repushes:
            return False
        tx, ty, tz = push.target_xyz
        px, py, pz = ee_position.tolist()
        to_target = (tx - px, ty - py, tz - pz)  # m world
        distance = norm3(*to_target)
        wanted_m_s = min(cfg.guide_speed_m_s, cfg.approach_rate_per_s * distance)
        if distance < cfg.arrived_m:  # near: coming means bound for the target itself (as _satisfied)
            coming = destination_miss_m(heading[:3], to_target, cfg.approach_rate_per_s) <= cfg.agree_m
        else:
            coming = _aligned(heading[:3], to_target, distance, 0.0, cfg.repush_speed_share * wanted_m_s,
                              self._cos_repush)
        if coming:
            push.away_since = None
            return False
        if push.away_since is None:
            push.away_since = t
        return t - push.away_since >= cfg.repush_after_s

    def _satisfied(self, t, push: _ActivePush, to_target, distance, turn, heading, effortless: bool) -> bool:
        """The robot heads where the person wants by itself (its commanded motion points at the
        aim, and any wanted turn too), or it has arrived and means to stay, for ``satisfied_hold_s``.

        Arrived alone is not enough: a robot held at the aim while its own command still leads
        away would leave as soon as the person let go. to_target, turn: 3 floats (m, rad) world;
        heading: 6 floats, the robot's commanded twist.
        """
        cfg, cos_limit = self.config, self._cos_satisfied
        if distance < cfg.arrived_m:  # the robot's own motion must end at the target, not merely near it
            ok = destination_miss_m(heading[:3], to_target, cfg.approach_rate_per_s) <= cfg.agree_m
        else:
            ok = effortless and _aligned(heading[:3], to_target, distance, 0.0, cfg.satisfied_speed_m_s, cos_limit)
        if turn is not None:
            ok = ok and _aligned(heading[3:], turn, norm3(*turn), _TURN_DONE_RAD, cfg.satisfied_speed_m_s, cos_limit)
        if ok:
            if push.satisfied_since is None:
                push.satisfied_since = t
            return t - push.satisfied_since >= cfg.satisfied_hold_s
        push.satisfied_since = None
        return False

    def _end(self, t: float) -> np.ndarray:
        if self._active is not None and self._active.record is not None and self._active.record.t_end is None:
            self._active.record.t_end = t
            self._news = True
        return ZERO_WRENCH

    def _finish(self, t: float) -> None:
        self._end(t)
        self._active = None

    # -- the hand ---------------------------------------------------------------------------------------
    def hand_goal(self, t: float) -> str | None:
        """The object the hand is reaching for at time t (None: resting)."""
        goal = None
        for waypoint in self.waypoints:
            if waypoint.at_s <= t:
                goal = waypoint.toward
        return goal

    def step_hand(self, t: float, dt: float, position_of) -> tuple[np.ndarray, np.ndarray]:
        """Advance the hand; returns position (3,) m and velocity (3,) m/s, world."""
        cfg, goal = self.config, self.hand_goal(t)
        if goal is None:
            gx, gy, gz = cfg.hand_rest_m
        else:
            gx, gy, gz = np.asarray(position_of(goal), dtype=float).tolist()
            gz += cfg.hand_height_m
        x, y, z = self._hand
        ox, oy, oz = gx - x, gy - y, gz - z  # m world, to the goal
        distance = norm3(ox, oy, oz)
        if distance > 1e-9:
            speed = min(distance, cfg.hand_speed_m_s * dt) / dt  # m/s
            vx, vy, vz = ox / distance * speed, oy / distance * speed, oz / distance * speed
        else:
            vx = vy = vz = 0.0
        self._hand = (x + vx * dt, y + vy * dt, z + vz * dt)
        return np.array(self._hand), np.array((vx, vy, vz))


def check_push_aims(rules: tuple[PushRule, ...], scene: Scene) -> None:
    """Every push of ``rules`` aims where the simulated iiwa can go, else a NudgebotError naming it."""
    for i, rule in enumerate(rules):
        check_push_aim(rule.when, rule.to, scene, f"human.push[{i}].to")


def check_push_aim(when: SemanticAction, to: str, scene: Scene, where: str) -> None:
    """The person pushes the hand to ``when``'s verb on ``to``, or over it: one of them must be reachable."""
    reasons = []
    for verb in dict.fromkeys((when.verb, Verb.MOVE)):
        position, orientation = attractor_pose(verb, scene[to].position)
        why = why_unreachable(position, orientation)
        if why is None:
            return
        reasons.append(f"{verb.value} at {plain_floats(position)} is {why}")
    raise NudgebotError(f"{where}: {to!r} at {plain_floats(scene[to].position)}: the person would push the hand where "
                        f"the arm cannot go ({'; '.join(reasons)}); expected an object the arm can reach")
