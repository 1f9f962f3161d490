"""Joint-limit margins of a torque-controlled arm: a spring that pushes a joint back out of the margin
inside its limit, and the cheap check of which joints are near one (plain floats: on 7 joints they
cost less than a few numpy calls, at the control rate)."""

from __future__ import annotations

from typing import Sequence

import numpy as np


def joints_outside(q: Sequence[float], low: Sequence[float], high: Sequence[float]) -> list[int]:
    """Indices of the joints not strictly inside (low, high); q, low, high rad, one float per joint."""
    return [j for j, (value, lo, hi) in enumerate(zip(q, low, high)) if not lo < value < hi]


def soft_limit_torque(q: np.ndarray, joints: Sequence[int], low_soft: Sequence[float], high_soft: Sequence[float],
                      stiffness: Sequence[float], out: np.ndarray) -> np.ndarray:
    """τ_limit = K (clip(q, low_soft, high_soft) − q) for ``joints``, zero elsewhere, into ``out``.

    q (n,) rad; low_soft, high_soft rad and stiffness N·m/rad per joint; out (n,) N·m, returned."""
    out.fill(0.0)
    for j in joints:
        qj = q.item(j)
        if qj < low_soft[j]:
            out[j] = (low_soft[j] - qj) * stiffness[j]
        elif qj > high_soft[j]:
            out[j] = (high_soft[j] - qj) * stiffness[j]
    return out
