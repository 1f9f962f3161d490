"""Can an arm follow a DS action to an attractor? The reach the scene loader and the planner's
action list rely on (docs/design.md "What the workspace check accepts, the arm reaches").

A linear DS moves the hand along the straight line to its attractor (the orientation turning the
short way, ahead of the path). :func:`walk` follows such lines the way the controller drives the arm:
resolved rates by damped least squares, the posture pull toward the arm's rest pose in the null
space, and each joint kept ``CLEAR_RAD`` inside its limit, outside the limit spring's band (a joint
that enters the band is kicked by its spring: a jolt of the hand). A segment is followed when the
hand keeps to the line (``PATH_TOLERANCE_*``), no joint turns faster than ``MAX_JOINT_STEP_RAD``
per step or presses into the band, and the walk ends within the tolerances of its end. Near the
base axis joint 1 is undetermined, so a segment passing closer than ``AXIS_CLEARANCE_M`` to it is not.
Before walking, an arm with a spherical shoulder and wrist (the iiwa) is asked whether its elbow can
place the wrist at all (:func:`wrist_span`).

An attractor is reachable when the arm gets there from its rest pose: straight, or by a route of
via poses (:mod:`nudgebot.robot.route`). It is pure numpy on the arm's chain
(:mod:`nudgebot.robot.chain`), batched over attractors: a few milliseconds per attractor (the
kitchen's 27 in 0.05 s); the answers are cached per arm and attractor.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from nudgebot.robot.chain import Chain, chain_named, forward

__all__ = ["AXIS_CLEARANCE_M", "CLEAR_RAD", "Walk", "axis_gap", "matrix_from_quat", "quat_from_matrix",
           "reachable", "rest_pose", "walk", "wrist_span", "why_unreachable", "why_unreachable_many"]

CLEAR_RAD = 0.155                  # kept inside each limit: just outside the limit spring's 0.15 rad band
STEP_M = 0.02                      # path step
SETTLE_STEPS = 10                  # steps at the segment's end once its path is walked
AXIS_CLEARANCE_M = 0.10            # a segment may not pass closer than this to the base axis
TOLERANCE_M = 0.005
PATH_TOLERANCE_M = 0.02            # the hand may lag this far behind the line's point it was sent to
PATH_TOLERANCE_RAD = 0.06
START_SLACK_RAD = 0.02
MAX_JOINT_STEP_RAD = 0.30          # per 2 cm of path: a joint turning faster than that cannot follow the DS
TOLERANCE_RAD = 0.02
_DAMPING = 1e-4                    # damped least squares, λ²
_POSTURE_GAIN = 0.05               # share of the posture error removed per step, in the null space
STRAIGHT_RAD = 0.30               # the elbow kept this far from straight: stretched out, the arm is singular
_ROT_RATIO = 1.5                   # A_o / A_p of the default DS: the turn runs ahead of the path


def matrix_from_quat(quat: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations of unit quaternions (N, 4) wxyz."""
    w, x, y, z = np.moveaxis(np.asarray(quat, dtype=float), -1, 0)
    return np.stack((np.stack((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)), -1),
                     np.stack((2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)), -1),
                     np.stack((2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)), -1)), -2)


def quat_from_matrix(rot: np.ndarray) -> np.ndarray:
    """(N, 4) wxyz, w ≥ 0, of rotations (N, 3, 3): from the largest of the four components."""
    m = np.asarray(rot, dtype=float)
    trace = m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2]
    roots = np.sqrt(np.maximum(np.stack((1 + trace, 1 + 2 * m[:, 0, 0] - trace, 1 + 2 * m[:, 1, 1] - trace,
                                         1 + 2 * m[:, 2, 2] - trace), 1), 1e-12))  # (N, 4): 2|w|, 2|x|, 2|y|, 2|z|
    wx, wy, wz = m[:, 2, 1] - m[:, 1, 2], m[:, 0, 2] - m[:, 2, 0], m[:, 1, 0] - m[:, 0, 1]  # 4 w·(x, y, z)
    xy, xz, yz = m[:, 0, 1] + m[:, 1, 0], m[:, 0, 2] + m[:, 2, 0], m[:, 1, 2] + m[:, 2, 1]  # 4 xy, 4 xz, 4 yz
    r0, r1, r2, r3 = roots.T
    candidates = np.stack((np.stack((r0 * r0, wx, wy, wz), 1) / (2 * r0[:, None]),
                           np.stack((wx, r1 * r1, xy, xz), 1) / (2 * r1[:, None]),
                           np.stack((wy, xy, r2 * r2, yz), 1) / (2 * r2[:, None]),
                           np.stack((wz, xz, yz, r3 * r3), 1) / (2 * r3[:, None])), 1)  # (N, 4, 4)
    quat = candidates[np.arange(len(m)), np.argmax(roots, axis=1)]
    quat *= np.where(quat[:, :1] < 0, -1.0, 1.0)
    return quat / np.linalg.norm(quat, axis=1, keepdims=True)


def _rotvec(rot: np.ndarray) -> np.ndarray:
    """(N, 3) rotation vectors (rad) of rotations (N, 3, 3): from the skew part, by the quaternion
    where the angle nears π (there the skew part vanishes)."""
    skew = np.stack((rot[:, 2, 1] - rot[:, 1, 2], rot[:, 0, 2] - rot[:, 2, 0], rot[:, 1, 0] - rot[:, 0, 1]), 1)
    cos = np.clip((rot[:, 0, 0] + rot[:, 1, 1] + rot[:, 2, 2] - 1.0) * 0.5, -1.0, 1.0)
    angle = np.arccos(cos)
    sin = np.sqrt(1.0 - cos * cos)
    out = skew * np.where(sin > 1e-9, angle / np.maximum(2.0 * sin, 1e-12), 0.5)[:, None]
    wide = angle > 2.5
    if wide.any():
        quat = quat_from_matrix(rot[wide])
        vec = quat[:, 1:]
        half = np.linalg.norm(vec, axis=1)
        out[wide] = vec * (2 * np.arctan2(half, quat[:, 0]) / np.maximum(half, 1e-12))[:, None]
    return out


def _exp(rotvec: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations of rotation vectors (N, 3) rad (Rodrigues)."""
    angle = np.linalg.norm(rotvec, axis=1)
    axis = rotvec / np.maximum(angle, 1e-12)[:, None]
    k = np.zeros((len(rotvec), 3, 3))
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -axis[:, 2], axis[:, 1], -axis[:, 0]
    k -= k.transpose(0, 2, 1)
    s, c = np.sin(angle)[:, None, None], (1 - np.cos(angle))[:, None, None]
    return np.eye(3) + s * k + c * (k @ k)


def axis_gap(start_xy: np.ndarray, end_xy: np.ndarray) -> np.ndarray:
    """(N,) distance (m) from the base axis (x = y = 0) to each segment between points (N, 2) m, from above."""
    span = end_xy - start_xy
    length_sq = np.einsum("ij,ij->i", span, span)
    along = np.clip(-np.einsum("ij,ij->i", start_xy, span) / np.maximum(length_sq, 1e-12), 0.0, 1.0)
    return np.linalg.norm(start_xy + along[:, None] * span, axis=1)


class Walk:
    """Where a walk ended: q (N, 7) rad; miss (N,) m and turn (N,) rad from the last segment's end;
    held (N, 7) bool: joints kept at ``CLEAR_RAD`` inside a limit; ok (N,) bool: every segment followed."""

    def __init__(self, q: np.ndarray, miss: np.ndarray, turn: np.ndarray, held: np.ndarray, ok: np.ndarray) -> None:
        self.q, self.miss, self.turn, self.held, self.ok = q, miss, turn, held, ok


def _bounds(chain: Chain, q: np.ndarray, clear_rad: float) -> tuple[np.ndarray, np.ndarray]:
    """(N, 7) rad: how far each joint may go, ``clear_rad`` inside its limits; a joint that starts
    within START_SLACK_RAD of that bound, or past it, may go START_SLACK_RAD deeper than it is, no
    more (the arm may stand there; its spring then pushes it out, away from the way on)."""
    lo, hi = chain.lower + clear_rad, chain.upper - clear_rad
    lo = np.where(q - START_SLACK_RAD < lo, np.minimum(lo, q - START_SLACK_RAD), lo)
    hi = np.where(q + START_SLACK_RAD > hi, np.maximum(hi, q + START_SLACK_RAD), hi)
    return lo, hi


def walk(chain: Chain, q: np.ndarray, segments: Sequence[tuple[np.ndarray, np.ndarray]],
         via_clear_rad: float = CLEAR_RAD) -> Walk:
    """Walk configurations ``q`` (N, 7) rad along straight segments: each (positions (N, 3) m,
    orientations (N, 4) wxyz), the end of the segment from where the walk then is. On every segment
    but the last, joints keep ``via_clear_rad`` inside their limits (a route's vias keep the arm
    away from its limits while it moves fast), on the last ``CLEAR_RAD``."""
    q = np.array(q, dtype=float)
    n = len(q)
    damping = _DAMPING * np.eye(6)
    ok = np.ones(n, dtype=bool)
    miss = turn = np.zeros(n)
    for index, (target_p, target_quat) in enumerate(segments):
        lo, hi = _bounds(chain, q, CLEAR_RAD if index == len(segments) - 1 else max(CLEAR_RAD, via_clear_rad))
        target_p = np.asarray(target_p, dtype=float)
        target_r = matrix_from_quat(target_quat)
        p0, r0, _ = forward(chain, q)
        ok &= axis_gap(p0[:, :2], target_p[:, :2]) >= AXIS_CLEARANCE_M
        whole_turn = _rotvec(target_r @ r0.transpose(0, 2, 1))  # (N, 3) rad
        lengths = np.linalg.norm(target_p - p0, axis=1)
        steps = np.maximum(1, np.ceil(lengths / STEP_M)).astype(int)
        aim_p, aim_r = p0, r0  # where the previous step aimed
        for k in range(1, int(steps.max()) + SETTLE_STEPS + 1):
            fraction = np.minimum(1.0, k / steps)[:, None]
            way_p = p0 + fraction * (target_p - p0)
            way_r = _exp(whole_turn * (1.0 - (1.0 - fraction) ** _ROT_RATIO)) @ r0
            p, r, jac = forward(chain, q)
            # the hand must follow the line, not only end on it: the DS pulls from wherever the arm is
            ok &= np.linalg.norm(aim_p - p, axis=1) <= PATH_TOLERANCE_M
            ok &= np.linalg.norm(_rotvec(aim_r @ r.transpose(0, 2, 1)), axis=1) <= PATH_TOLERANCE_RAD
            error = np.concatenate((way_p - p, _rotvec(way_r @ r.transpose(0, 2, 1))), axis=1)  # (N, 6)
            pinv = np.linalg.solve(jac @ jac.transpose(0, 2, 1) + damping, jac).transpose(0, 2, 1)  # (N, 7, 6)
            posture = _POSTURE_GAIN * (chain.home - q)
            dq = np.einsum("nij,nj->ni", pinv, error - np.einsum("nij,nj->ni", jac, posture)) + posture
            ok &= np.abs(dq).max(axis=1) <= MAX_JOINT_STEP_RAD
            free = q + dq
            q = np.clip(free, lo, hi)
            # a joint the walk must hold at CLEAR_RAD: the real arm's would press into its limit spring
            ok &= np.abs(free - q).max(axis=1) <= 1e-3
            aim_p, aim_r = way_p, way_r
        p, r, _ = forward(chain, q)
        miss = np.linalg.norm(target_p - p, axis=1)
        turn = np.linalg.norm(_rotvec(target_r @ r.transpose(0, 2, 1)), axis=1)
        ok &= (miss <= TOLERANCE_M) & (turn <= TOLERANCE_RAD)
    held = (q <= chain.lower + CLEAR_RAD + 1e-6) | (q >= chain.upper - CLEAR_RAD - 1e-6)
    return Walk(q, miss, turn, held, ok)


def rest_pose(arm: str = "iiwa") -> tuple[np.ndarray, np.ndarray]:
    """The end effector's pose at the arm's rest pose: position (3,) m, quaternion (4,) wxyz, base frame."""
    chain = chain_named(arm)
    p, r, _ = forward(chain, chain.home[None])
    return p[0], quat_from_matrix(r)[0]


def _key(position, orientation) -> tuple[float, ...]:
    return tuple(round(float(v), 4) for v in (*position, *orientation))


_KNOWN: dict[tuple[str, tuple[float, ...]], str | None] = {}  # (arm, attractor) -> the answer


def wrist_span(chain: Chain) -> tuple[float, float] | None:
    """For a spherical shoulder and wrist: the shoulder–wrist distances (m) the elbow allows, from
    bent to ``CLEAR_RAD`` inside its limit to ``STRAIGHT_RAD`` short of straight; else None."""
    if chain.srs is None:
        return None
    _, upper, fore, _ = chain.srs
    bend = min(-chain.lower[3], chain.upper[3]) - CLEAR_RAD
    return (math.sqrt(upper ** 2 + fore ** 2 + 2 * upper * fore * math.cos(bend)),
            math.sqrt(upper ** 2 + fore ** 2 + 2 * upper * fore * math.cos(STRAIGHT_RAD)))


def _wrist_reasons(chain: Chain, positions: np.ndarray, orientations: np.ndarray) -> list[str | None]:
    """Attractors whose wrist the elbow cannot place, whatever the path: a sentence each, else None."""
    span = wrist_span(chain)
    if span is None:
        return _envelope_reasons(chain, positions, orientations)
    shoulder_z, _, _, to_ee = chain.srs
    wrist = positions - to_ee * matrix_from_quat(orientations)[:, :, 2]  # (N, 3) m
    gap = np.linalg.norm(wrist - (0.0, 0.0, shoulder_z), axis=1)
    reasons: list[str | None] = []
    for d in gap.tolist():
        if d < span[0]:
            reasons.append(f"too close to the {chain.name}'s shoulder: the wrist would be {d:.3f} m from it, and "
                           f"the elbow, kept {CLEAR_RAD} rad inside its limit, holds it at least {span[0]:.3f} m away")
        elif d > span[1]:
            reasons.append(f"beyond the {chain.name}'s reach: the wrist would be {d:.3f} m from the shoulder, "
                           f"at most {span[1]:.3f} m with the elbow bent")
        else:
            reasons.append(None)
    return reasons


def _held(held: np.ndarray) -> str:
    joints = [str(j + 1) for j in range(7) if held[j]]
    if not joints:
        return ""
    return (f", with joint{'s' if len(joints) > 1 else ''} {', '.join(joints)} held {CLEAR_RAD} rad inside "
            f"{'their limits' if len(joints) > 1 else 'its limit'}")


def _envelope_reasons(chain: Chain, positions: np.ndarray, orientations: np.ndarray) -> list[str | None]:
    """Attractors outside the chain's conservative envelope (``Chain.envelope``): a sentence each, else None."""
    if chain.envelope is None:
        return [None] * len(positions)
    min_radius, shoulder_z, to_ee, max_reach = chain.envelope
    wrist = positions - to_ee * matrix_from_quat(orientations)[:, :, 2]  # (N, 3) m
    radius = np.hypot(positions[:, 0], positions[:, 1])
    reach = np.linalg.norm(wrist - (0.0, 0.0, shoulder_z), axis=1)
    reasons: list[str | None] = []
    for r, d in zip(radius.tolist(), reach.tolist()):
        if r < min_radius:
            reasons.append(f"{r:.3f} m from the {chain.name}'s base axis (expected at least {min_radius} m)")
        elif d > max_reach:
            reasons.append(f"beyond the {chain.name}'s reach: the wrist would be {d:.3f} m from the shoulder "
                           f"(expected at most {max_reach} m)")
        else:
            reasons.append(None)
    return reasons


def _judge(arm: str, positions: np.ndarray, orientations: np.ndarray) -> list[str | None]:
    from nudgebot.robot.route import routes_from  # the route builds on this module's walk

    chain = chain_named(arm)
    reasons = _wrist_reasons(chain, positions, orientations)
    todo = np.array([i for i, reason in enumerate(reasons) if reason is None], dtype=int)
    if not len(todo):
        return reasons
    straight = walk(chain, np.repeat(chain.home[None], len(todo), axis=0), [(positions[todo], orientations[todo])])
    rest = forward(chain, chain.home[None])[0][0]
    failed = todo[~straight.ok]
    routes = routes_from(chain, np.repeat(chain.home[None], len(failed), axis=0), positions[failed],
                         orientations[failed], straight=False)
    gaps = axis_gap(np.repeat(rest[None, :2], len(failed), axis=0), positions[failed, :2])
    for i, row, route, gap in zip(failed, np.flatnonzero(~straight.ok), routes, gaps.tolist()):
        if route.ok:
            continue
        if gap < AXIS_CLEARANCE_M:
            straight_text = f"the straight path passes {gap:.3f} m from the base axis, where joint 1 is undetermined"
        else:
            straight_text = (f"the straight path ends {float(straight.miss[row]):.3f} m and "
                             f"{float(straight.turn[row]):.2f} rad from it{_held(straight.held[row])}")
        end = route.walk
        reasons[i] = (f"out of the {chain.name}'s reach: {straight_text}, and the way round the base ends "
                      f"{float(end.miss[0]):.3f} m and {float(end.turn[0]):.2f} rad from it{_held(end.held[0])}")
    return reasons


def why_unreachable_many(positions, orientations, arm: str = "iiwa") -> list[str | None]:
    """For each attractor (positions (N, 3) m, orientations (N, 4) wxyz, base frame): why ``arm``
    cannot get its hand there from its rest pose — a sentence in plain numbers — or None if it can.
    The new ones are walked in one batch; every answer is cached per arm and attractor."""
    arm = arm.lower()
    positions = np.asarray(positions, dtype=float).reshape(-1, 3)
    orientations = np.asarray(orientations, dtype=float).reshape(-1, 4)
    keys = [_key(p, o) for p, o in zip(positions, orientations)]
    fresh = list(dict.fromkeys(key for key in keys if (arm, key) not in _KNOWN))
    if fresh:
        batch = np.array(fresh)
        for key, reason in zip(fresh, _judge(arm, batch[:, :3], batch[:, 3:])):
            _KNOWN[(arm, key)] = reason
    return [_KNOWN[(arm, key)] for key in keys]


def why_unreachable(position, orientation, arm: str = "iiwa") -> str | None:
    """Why ``arm`` cannot get its hand to the attractor ``position`` (3,) m, ``orientation`` (4,) wxyz
    (base frame) from its rest pose — a sentence — or None if it can."""
    return why_unreachable_many([position], [orientation], arm)[0]


def reachable(position, orientation, arm: str = "iiwa") -> bool:
    """Whether ``arm`` gets its hand to the attractor (:func:`why_unreachable`)."""
    return why_unreachable(position, orientation, arm) is None
