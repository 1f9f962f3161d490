"""Where the FR3 can put its hand pointing down: a conservative geometric check of the arm's reach.

The hand points down, so its wrist centre stands ``WRIST_ABOVE_EE_M`` above the end effector; the
shoulder (joint 2) is ``SHOULDER_Z_M`` above the base; shoulder to wrist spans at most 0.316 + 0.384 m
with the elbow straight (FR3 DH parameters), of which ``MAX_REACH_M`` keeps a margin. Close to the base
axis joint 1 is undetermined, hence ``MIN_RADIUS_M``.
"""

from __future__ import annotations

import math

SHOULDER_Z_M = 0.333
WRIST_ABOVE_EE_M = 0.21          # flange 0.107 + the Franka Hand's TCP 0.1034
MAX_REACH_M = 0.66               # of 0.70 m shoulder to wrist
MIN_RADIUS_M = 0.25


def why_fr3_unreachable(position) -> str | None:
    """Why the FR3 cannot hold its hand pointing down at ``position`` (3 floats, m, base frame), or None."""
    x, y, z = (float(v) for v in position)
    radius = math.hypot(x, y)
    if radius < MIN_RADIUS_M:
        return f"{radius:.3f} m from the base axis (expected at least {MIN_RADIUS_M} m)"
    reach = math.dist((x, y, z + WRIST_ABOVE_EE_M), (0.0, 0.0, SHOULDER_Z_M))
    if reach > MAX_REACH_M:
        return f"{reach:.3f} m from the shoulder to the wrist (expected at most {MAX_REACH_M} m)"
    return None


def fr3_reachable(position, orientation=None) -> bool:
    """:func:`why_fr3_unreachable` as the session's ``reachable(position (3,), orientation (4,))``."""
    return why_fr3_unreachable(position) is None
