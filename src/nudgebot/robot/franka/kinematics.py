"""The Franka FR3's forward kinematics from its Denavit–Hartenberg parameters (Craig's convention, as
Franka documents them): the link frames from the base to the flange, for viewers.

pylibfranka gives the EE pose (``O_T_EE``) but no per-link pose; these are pure functions of q.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

__all__ = ["FR3_DH", "fr3_frames", "fr3_link_origins"]

# (a m, d m, α rad) of joints 1..7, then the flange (θ = 0); each frame: RotX(α) TransX(a) RotZ(θ) TransZ(d)
FR3_DH = (
    (0.0, 0.333, 0.0),
    (0.0, 0.0, -math.pi / 2),
    (0.0, 0.316, math.pi / 2),
    (0.0825, 0.0, math.pi / 2),
    (-0.0825, 0.384, -math.pi / 2),
    (0.0, 0.0, math.pi / 2),
    (0.088, 0.0, math.pi / 2),
    (0.0, 0.107, 0.0),
)


def _dh(a: float, d: float, alpha: float, theta: float) -> np.ndarray:
    """One modified-DH transform (4, 4)."""
    ca, sa, ct, st = math.cos(alpha), math.sin(alpha), math.cos(theta), math.sin(theta)
    return np.array([[ct, -st, 0.0, a],
                     [st * ca, ct * ca, -sa, -d * sa],
                     [st * sa, ct * sa, ca, d * ca],
                     [0.0, 0.0, 0.0, 1.0]])


def fr3_frames(q: Sequence[float]) -> np.ndarray:
    """The frames of joints 1..7 and the flange (8, 4, 4), base frame, for joint angles q (7 floats, rad)."""
    frames = np.zeros((8, 4, 4))
    pose = np.eye(4)
    for i, (a, d, alpha) in enumerate(FR3_DH):
        pose = pose @ _dh(a, d, alpha, q[i] if i < 7 else 0.0)
        frames[i] = pose
    return frames


def fr3_link_origins(q: Sequence[float]) -> np.ndarray:
    """(9, 3) m base frame: the base, the origins of joints 1..7's frames, and the flange."""
    origins = np.zeros((9, 3))
    origins[1:] = fr3_frames(q)[:, :3, 3]
    return origins
