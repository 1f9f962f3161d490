"""Two 7-DoF arms as serial chains of revolute joints, and their forward kinematics batched over
configurations: pure numpy (no MuJoCo), so the task layer can ask where an arm reaches.

Each joint turns about the z axis of its own frame; a link's fixed transform from the previous
joint's frame (translation, then rotation) comes first. The iiwa14's chain is the shipped MJCF's
(``assets/iiwa14.xml``, bodies ``iiwa_link1..7`` and the site ``ee``); the FR3's is Franka's
modified DH parameters (:data:`nudgebot.robot.franka.kinematics.FR3_DH`) with the Franka Hand's TCP
and the tool turn nudgebot reads its end effector with (``FrankaConfig.tool_yaw_rad`` = π).
tests/robot/test_chain.py checks both against MuJoCo and the DH frames.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nudgebot.errors import NudgebotError
from nudgebot.robot.franka.config import FR3_JOINT_LOWER_RAD, FR3_JOINT_UPPER_RAD
from nudgebot.robot.franka.kinematics import FR3_DH

__all__ = ["Chain", "FR3", "IIWA14", "chain_named", "forward"]


def _quat_matrix(w: float, x: float, y: float, z: float) -> np.ndarray:
    """(3, 3) rotation of a unit quaternion wxyz."""
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class Chain:
    """A 7-joint arm. offsets (7, 3) m and turns (7, 3, 3): each joint frame in its parent's, before
    the joint's own turn about z; tool_offset (3,) m and tool_turn (3, 3): the end effector in the
    last joint's frame. lower, upper (7,) rad: the joint limits; home (7,) rad: the rest pose the
    posture spring pulls toward; margin_rad: the limit spring's band before each limit. srs, for a
    spherical shoulder and wrist: (shoulder height m, shoulder to elbow m, elbow to wrist m, wrist
    centre to end effector along the tool's z m), with joint 4 the elbow; None otherwise. envelope,
    a conservative bound for an arm without one: (least distance from the base axis m, shoulder
    height m, wrist centre to end effector along the tool's z m, most shoulder to wrist m)."""

    name: str
    offsets: np.ndarray
    turns: np.ndarray
    tool_offset: np.ndarray
    tool_turn: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    home: np.ndarray
    margin_rad: float = 0.15
    srs: tuple[float, float, float, float] | None = None
    envelope: tuple[float, float, float, float] | None = None

    def __post_init__(self) -> None:
        shapes = {"offsets": (7, 3), "turns": (7, 3, 3), "tool_offset": (3,), "tool_turn": (3, 3),
                  "lower": (7,), "upper": (7,), "home": (7,)}
        for field_name, shape in shapes.items():
            value = np.asarray(getattr(self, field_name), dtype=float)
            if value.shape != shape or not np.all(np.isfinite(value)):
                raise ValueError(f"Chain.{field_name}: expected finite {shape}, got {value.shape}")
            value.setflags(write=False)
            object.__setattr__(self, field_name, value)
        if not np.all(self.lower + 2 * self.margin_rad < self.upper):
            raise ValueError("Chain: expected each joint's range wider than twice its margin")


def forward(chain: Chain, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """End-effector pose and Jacobian of ``q`` (N, 7) rad: position (N, 3) m, rotation (N, 3, 3),
    Jacobian (N, 6, 7) [linear; angular], base frame."""
    q = np.asarray(q, dtype=float)
    n = q.shape[0]
    rot = np.broadcast_to(np.eye(3), (n, 3, 3))
    pos = np.zeros((n, 3))
    axes, origins = np.empty((n, 7, 3)), np.empty((n, 7, 3))
    cq, sq = np.cos(q), np.sin(q)
    for j in range(7):
        pos = pos + rot @ chain.offsets[j]
        rot = rot @ chain.turns[j]  # a new array: its columns may be overwritten below
        axes[:, j], origins[:, j] = rot[:, :, 2], pos
        c, s = cq[:, j, None], sq[:, j, None]
        x, y = rot[:, :, 0].copy(), rot[:, :, 1].copy()
        rot[:, :, 0] = c * x + s * y  # rot @ Rz(q_j)
        rot[:, :, 1] = c * y - s * x
    ee = pos + rot @ chain.tool_offset
    rot = rot @ chain.tool_turn
    jac = np.empty((n, 6, 7))
    jac[:, :3] = np.cross(axes, ee[:, None, :] - origins).transpose(0, 2, 1)
    jac[:, 3:] = axes.transpose(0, 2, 1)
    return ee, rot, jac


_H = 0.7071067811865476
_IIWA_LINKS = (  # (pos m, quat wxyz) of iiwa_link1..7 in their parent body, from assets/iiwa14.xml
    ((0.0, 0.0, 0.1575), (1.0, 0.0, 0.0, 0.0)),
    ((0.0, 0.0, 0.2025), (0.0, 0.0, _H, _H)),
    ((0.0, 0.2045, 0.0), (0.0, 0.0, _H, _H)),
    ((0.0, 0.0, 0.2155), (_H, _H, 0.0, 0.0)),
    ((0.0, 0.1845, 0.0), (0.0, 0.0, _H, _H)),
    ((0.0, 0.0, 0.2155), (_H, _H, 0.0, 0.0)),
    ((0.0, 0.081, 0.0), (0.0, 0.0, _H, _H)),
)
_IIWA_LIMITS = np.array([2.96705972839, 2.09439510239, 2.96705972839, 2.09439510239, 2.96705972839,
                         2.09439510239, 3.05432619099])

# iiwa14.HOME_Q (that module loads MuJoCo, which the task layer may not): tests/robot/test_chain.py checks it
IIWA_HOME_Q = np.array([0.0, 0.4784134, 0.0, -1.7896341, 0.0, 0.8735452, 0.0])

IIWA14 = Chain(
    name="iiwa",
    offsets=np.array([p for p, _ in _IIWA_LINKS]),
    turns=np.array([_quat_matrix(*quat) for _, quat in _IIWA_LINKS]),
    tool_offset=np.array([0.0, 0.0, 0.045]),
    tool_turn=np.eye(3),
    lower=-_IIWA_LIMITS,
    upper=_IIWA_LIMITS,
    home=IIWA_HOME_Q,
    srs=(0.36, 0.42, 0.40, 0.126),
)

# The FR3: frame i = RotX(α) TransX(a) RotZ(θ) TransZ(d) = Trans(a, 0, 0) RotX(α) TransZ(d) · RotZ(θ)
FR3_HAND_TCP_M = 0.1034           # the Franka Hand's TCP beyond the flange
FR3_TOOL_YAW_RAD = math.pi        # FrankaConfig.tool_yaw_rad: the frame nudgebot reads is O_T_EE turned by it
FR3_HOME_Q = np.array([0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4])  # Franka's ready pose
FR3 = Chain(
    name="FR3",
    offsets=np.array([(a, 0.0, 0.0) + _rot_x(alpha) @ (0.0, 0.0, d) for a, d, alpha in FR3_DH[:7]]),
    turns=np.array([_rot_x(alpha) for _, _, alpha in FR3_DH[:7]]),
    tool_offset=np.array([0.0, 0.0, FR3_DH[7][1] + FR3_HAND_TCP_M]),
    tool_turn=_rot_z(-math.pi / 4) @ _rot_z(FR3_TOOL_YAW_RAD),
    lower=np.array(FR3_JOINT_LOWER_RAD),
    upper=np.array(FR3_JOINT_UPPER_RAD),
    home=FR3_HOME_Q,
    # shoulder to wrist spans 0.316 + 0.384 m with the elbow straight: kept to 0.66 m; near the base axis
    # joint 1 is undetermined (the FR3's earlier geometric check, kept as the outer bound)
    envelope=(0.25, 0.333, 0.21, 0.66),
)

_CHAINS = {"iiwa": IIWA14, "fr3": FR3}


def chain_named(name: str) -> Chain:
    """The chain of arm ``name`` ("iiwa" or "fr3", any case)."""
    try:
        return _CHAINS[name.lower()]
    except KeyError:
        raise NudgebotError(f"arm {name!r}: expected one of {sorted(_CHAINS)}") from None
