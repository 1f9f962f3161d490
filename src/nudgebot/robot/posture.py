"""The 7-DoF arm's self-motion: a weak posture spring in the null space of its 6×7 Jacobian.

Pure mathematics for :class:`nudgebot.robot.iiwa.arm.MujocoRobot`: the null vector from the
signed 6×6 minors of J (its norm is the manipulability sqrt(det(J Jᵀ)), Cauchy–Binet),
and the posture torque projected onto it, which exerts no wrench at the end effector.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

MIN_MANIPULABILITY = 1e-4  # below this J is treated as singular: no null-space term
_MINOR_COLUMNS = np.array([[j for j in range(7) if j != i] for i in range(7)])  # (7, 6)
_MINOR_SIGNS = [(-1.0) ** i for i in range(7)]


def null_space_torque(jacobian: np.ndarray, q: Sequence[float], qd: Sequence[float], home: Sequence[float],
                      stiffness: float, damping: float) -> list[float] | None:
    """τ_null = n̂ n̂ᵀ (−K_p (q − q_home) − K_d q̇), 7 floats N·m, or None near a singularity.

    jacobian (6, 7) world [lin; ang]; q, home rad and qd rad/s (7 floats each); stiffness N·m/rad,
    damping N·m·s/rad. Plain floats after the one batched determinant: cheaper than ten numpy calls.
    """
    minors = np.linalg.det(jacobian[:, _MINOR_COLUMNS].transpose(1, 0, 2)).tolist()  # (7,)
    nvec = [m * s for m, s in zip(minors, _MINOR_SIGNS)]
    norm = math.hypot(*nvec)
    if norm < MIN_MANIPULABILITY:
        return None
    tau0 = [-stiffness * (a - h) - damping * v for a, h, v in zip(q, home, qd)]
    along = sum(n * t for n, t in zip(nvec, tau0)) / (norm * norm)  # (n̂·τ0) / |n| with n̂ = n / |n|
    return [n * along for n in nvec]
