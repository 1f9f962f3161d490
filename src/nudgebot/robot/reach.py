"""Can the simulated iiwa14 follow a DS action from its rest pose to an attractor? (issue 21, item 4)

The scene's band check (radius and height from the base) accepts points the arm
cannot reach, or reaches only by a path it cannot follow: straight over the base,
or with the elbow folded past its limit. A linear DS moves the end effector along
the straight line to its attractor (the orientation turning along the short
way), so this check walks that line from the rest pose (``HOME_Q``) as the
controller would ask it to, by resolved rates — damped least squares for the
path, the same posture pull toward ``HOME_Q`` in the null space as the
simulator's, each joint held where the robot's limit spring holds it (``CLIP_RAD``
inside its limit) — and refuses the attractor when the walk ends farther than
the tolerance from it: out of reach, typically with the elbow folded to its
limit (an attractor too close to the shoulder for a hand pointing down), or
stretched out. A path that crosses the base axis (within ``AXIS_CLEARANCE_M``) is
refused outright: there joint 1 is undetermined; over the grid the arm stalled on
such a path (directly behind the base at 0.5 m height), or took twice as long.

It is a kinematic walk of 1 cm steps on the bare arm model, cheap next to an episode
(docs/performance.md); results are cached. tests/robot/test_reach.py checks, at points behind the
base and at the height limits, that what it accepts the closed loop reaches in a
time bounded by the distance (docs/tools/reach_grid.py: the whole grid).
"""

from __future__ import annotations

import functools
import math

import mujoco
import numpy as np

from nudgebot.geometry import orientation_error, quat_multiply, rotvec_to_quat
from nudgebot.robot.iiwa14 import EE_SITE, HOME_Q, JOINT_NAMES, load_model

CLIP_RAD = 0.12                    # the robot's limit spring starts 0.15 rad inside a limit and holds ~0.03 in
STEP_M = 0.02                      # path step
SETTLE_STEPS = 8                   # steps at the attractor once the path is walked
AXIS_CLEARANCE_M = 0.05           # the straight path may not cross the base axis closer than this
TOLERANCE_M = 0.005
TOLERANCE_RAD = 0.02
_DAMPING = 1e-4                    # damped least squares, λ²
_POSTURE_GAIN = 0.05               # share of the posture error removed per step, in the null space
_ROT_RATIO = 1.5                   # A_o / A_p of the default DS: the turn runs ahead of the path


class _Arm:
    """The bare iiwa14 model, its data and limits: one per process (a kinematic scratchpad)."""

    def __init__(self) -> None:
        self.model = load_model()
        self.data = mujoco.MjData(self.model)
        ids = [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in JOINT_NAMES]
        self.lo = self.model.jnt_range[ids, 0] + CLIP_RAD  # (7,) rad
        self.hi = self.model.jnt_range[ids, 1] - CLIP_RAD
        self.site = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, EE_SITE)
        self.jac = np.zeros((6, self.model.nv))

    def pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position (3,) m, quaternion (4,) wxyz, Jacobian (6, 7) [lin; ang]) of the EE site, world."""
        d = self.data
        d.qpos[:7] = q
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_comPos(self.model, d)  # the Jacobian reads cdof and subtree_com
        mujoco.mj_jacSite(self.model, d, self.jac[:3], self.jac[3:], self.site)
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, d.site_xmat[self.site])
        return d.site_xpos[self.site].copy(), quat, self.jac[:, :7].copy()


@functools.lru_cache(maxsize=1)
def _arm() -> _Arm:
    return _Arm()


def rest_pose() -> tuple[np.ndarray, np.ndarray]:
    """The end effector's pose at ``HOME_Q``: position (3,) m, quaternion (4,) wxyz, world."""
    position, quat, _ = _arm().pose(HOME_Q)
    return position, quat


def _axis_distance(start_xy: np.ndarray, end_xy: np.ndarray) -> float:
    """Distance (m) from the base axis (x = y = 0) to the segment between two points (2,) m, seen from above."""
    span = end_xy - start_xy
    along = 0.0 if not span.any() else float(np.clip(-start_xy.dot(span) / span.dot(span), 0.0, 1.0))
    return float(np.linalg.norm(start_xy + along * span))


@functools.lru_cache(maxsize=4096)
def _why_not(position: tuple[float, float, float], quat: tuple[float, float, float, float]) -> str | None:
    arm, target_p, target_q = _arm(), np.array(position), np.array(quat)
    q = HOME_Q.copy()
    p0, q0, _ = arm.pose(q)
    axis_gap = _axis_distance(p0[:2], target_p[:2])
    if axis_gap < AXIS_CLEARANCE_M:
        return (f"the straight path there from the rest pose crosses the base axis ({axis_gap:.3f} m from it), "
                f"where joint 1 is undetermined and the arm stalls")
    turn = orientation_error(target_q, q0)  # (3,) rad, the whole turn
    length = float(np.linalg.norm(target_p - p0))
    steps = max(1, int(math.ceil(length / STEP_M)))
    damping = _DAMPING * np.eye(6)
    for k in range(1, steps + SETTLE_STEPS + 1):  # the path, then a few steps to settle on the attractor
        fraction = min(1.0, k / steps)
        way_p = p0 + fraction * (target_p - p0)
        way_q = quat_multiply(rotvec_to_quat(turn * (1.0 - (1.0 - fraction) ** _ROT_RATIO)), q0)
        p, quat_now, jac = arm.pose(q)
        error = np.concatenate((way_p - p, orientation_error(way_q, quat_now)))  # (6,) m, rad
        pinv = np.linalg.solve(jac @ jac.T + damping, jac).T  # (7, 6) damped J⁺ (J Jᵀ symmetric)
        posture = _POSTURE_GAIN * (HOME_Q - q)
        dq = pinv @ (error - jac @ posture) + posture  # J⁺ e + (I − J⁺J) posture
        q = np.clip(q + dq, arm.lo, arm.hi)
    p, quat_now, _ = arm.pose(q)
    miss, turn = float(np.linalg.norm(target_p - p)), float(np.linalg.norm(orientation_error(target_q, quat_now)))
    if miss > TOLERANCE_M or turn > TOLERANCE_RAD:
        held = [j + 1 for j in range(7) if not arm.lo[j] + 1e-6 < q[j] < arm.hi[j] - 1e-6]
        limits = f", with joint(s) {held} at their limits" if held else ""
        return (f"out of the arm's reach from its rest pose: the hand gets no closer than {miss:.3f} m and "
                f"{turn:.2f} rad{limits}")
    return None


def reachable(position, orientation) -> bool:
    """Whether the arm can follow a linear DS from its rest pose to the attractor (:func:`why_unreachable`)."""
    return why_unreachable(position, orientation) is None


def why_unreachable(position, orientation) -> str | None:
    """Why the arm cannot follow a linear DS from its rest pose to the attractor ``position`` (3,) m,
    ``orientation`` (4,) wxyz, world — a sentence — or None if it can."""
    key_p = tuple(round(float(v), 4) for v in position)
    key_q = tuple(round(float(v), 4) for v in orientation)
    return _why_not(key_p, key_q)

