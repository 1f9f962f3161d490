"""Joint-limit margins of a torque-controlled arm: a spring that pushes a joint back out of the margin
inside its limit, the resistance (the paper's η9) that takes most of a commanded torque driving a joint
deeper into that margin, and the cheap check of which joints are near one (plain floats: on 7 joints
they cost less than a few numpy calls, at the control rate). docs/design.md "Joint-limit resistance (η9)"."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from nudgebot.errors import NudgebotError

# η9, the paper's table: of a commanded torque driving a joint into its limit, the fraction left at the limit
JOINT_LIMIT_RESISTANCE = 0.1


def check_limit_resistance(owner: str, value: object) -> float:
    """``value`` as a float if it is a number in [0, 1], else a NudgebotError naming ``owner.limit_resistance``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 <= value <= 1.0:
        raise NudgebotError(f"{owner}.limit_resistance: expected a number in [0, 1] (η9: the fraction of a "
                            f"commanded torque into a joint limit left at the limit; 1 = no resistance), "
                            f"got {value!r}")
    return float(value)


def joints_outside(q: Sequence[float], low: Sequence[float], high: Sequence[float]) -> list[int]:
    """Indices of the joints not strictly inside (low, high); q, low, high rad, one float per joint."""
    return [j for j, (value, lo, hi) in enumerate(zip(q, low, high)) if not lo < value < hi]


def resistance_torque(torque_nm: float, q_rad: float, low_soft_rad: float, high_soft_rad: float,
                      margin_rad: float, keep: float) -> float:
    """The torque (N·m) to add to one joint's commanded ``torque_nm`` so that, of a command driving the
    joint deeper into a limit margin, the fraction ``1 − (1 − keep) s`` remains, ``s`` the depth into
    the margin (0 at its edge ``low_soft_rad`` / ``high_soft_rad``, 1 at the hard limit and beyond,
    linear between; ``margin_rad`` > 0 its width). Zero outside the margins and for a command out of
    the limit; never of the command's sign, never larger than it. ``keep`` is η9, in [0, 1]."""
    if torque_nm > 0.0 and q_rad > high_soft_rad:
        depth = (q_rad - high_soft_rad) / margin_rad
    elif torque_nm < 0.0 and q_rad < low_soft_rad:
        depth = (low_soft_rad - q_rad) / margin_rad
    else:
        return 0.0
    return -(1.0 - keep) * (depth if depth < 1.0 else 1.0) * torque_nm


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


def add_resistance(command: np.ndarray, q: np.ndarray, joints: Sequence[int], low_soft: Sequence[float],
                   high_soft: Sequence[float], margin_rad: float, keep: float, out: np.ndarray) -> np.ndarray:
    """``out`` += :func:`resistance_torque` of ``command`` (n,) N·m for ``joints`` (q (n,) rad), returned."""
    if keep != 1.0:
        for j in joints:
            out[j] += resistance_torque(command.item(j), q.item(j), low_soft[j], high_soft[j], margin_rad, keep)
    return out

