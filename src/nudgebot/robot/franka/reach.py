"""Where the FR3 can put its hand: the walk of :mod:`nudgebot.robot.reach` on the FR3's chain
(:data:`nudgebot.robot.chain.FR3`, Franka's DH parameters, the Franka Hand's TCP), from Franka's
ready pose, each joint kept outside its limit spring's band.
"""

from __future__ import annotations

import numpy as np

from nudgebot.robot.reach import rest_pose, why_unreachable

__all__ = ["fr3_reachable", "why_fr3_unreachable"]


def why_fr3_unreachable(position, orientation=None) -> str | None:
    """Why the FR3 cannot get its hand to ``position`` (3 floats, m, base frame) with ``orientation``
    (4 floats wxyz; None: pointing down, as at its ready pose), or None."""
    quat = rest_pose("fr3")[1] if orientation is None else np.asarray(orientation, dtype=float)
    return why_unreachable(position, quat, "fr3")


def fr3_reachable(position, orientation=None) -> bool:
    """:func:`why_fr3_unreachable` as the session's ``reachable(position (3,), orientation (4,))``."""
    return why_fr3_unreachable(position, orientation) is None
