"""The legs of one action: a DS toward each via pose of its route, then the action's own DS
(docs/design.md "From any reachable pose to any reachable pose").

The route is chosen when the action starts, and again from where the arm is whenever the action's
target changes or a person lets go (:meth:`Legs.start`); in between the session asks
:meth:`Legs.passed` at the belief rate whether the hand has come close enough to the current via to
take the next leg: the next leg's velocity is ramped in from the share of it closest to the current
leg's, so a via on a straight way on is passed wide and fast, a sharp turn close and slow. A leg is a linear DS like the action's (the rotation gain the action's, the
position gain the fastest of the paper's range), so the confidence, the belief and the correction
logic work on every leg as on a straight action.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from nudgebot.ds import A_POS_RANGE, DSAction
from nudgebot.geometry import pose_error_norms

__all__ = ["PASS_M", "PASS_RAD", "Legs", "RoutePlanner"]

PASS_M = (0.03, 0.12)  # the hand this close to a via (and turned to within PASS_RAD) takes the next leg:
PASS_RAD = 0.15        # the wider the straighter the way on, so the handover jolts by at most HANDOVER_M_S
HANDOVER_M_S = 0.02    # the jump of the desired velocity at a via (a sharp turn is passed closer)
VIA_A_POS = A_POS_RANGE[0]  # a via leg at the fastest gain of the paper's range: each leg slows at its end

# (joints q (7,) rad, target position (3,) m, target orientation (4,) wxyz) -> via positions (M, 3) m,
# via orientations (M, 4) wxyz; M = 0: the straight line
RoutePlanner = Callable[[np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


class Legs:
    """The remaining legs of the running action. ``planner`` None: always the straight line (the paper)."""

    def __init__(self, planner: RoutePlanner | None = None) -> None:
        self.planner = planner
        self._vias: list[DSAction] = []
        self._target: DSAction | None = None
        self.planned: list[np.ndarray] = []  # the vias (M, 3) m each start chose, in order (reports, tests)

    @property
    def tracked(self) -> DSAction | None:
        """The DS of the current leg: the next via's, else the action's own."""
        return self._vias[0] if self._vias else self._target

    @property
    def on_via(self) -> bool:
        """Whether a via leg is running (the action's own DS is still to come)."""
        return bool(self._vias)

    def start(self, joints: Callable[[], np.ndarray], target: DSAction) -> DSAction:
        """Choose the route from the arm's joints (``joints()``: q (7,) rad, asked only if there is a
        planner: a real arm's read may wait for its next state) to ``target``; the DS to track now."""
        self._target = target
        self._vias = []
        if self.planner is not None:
            q = np.asarray(joints(), dtype=float)
            positions, orientations = self.planner(q, target.position, target.orientation)
            self._vias = [DSAction.from_scalar_gains(p, o, VIA_A_POS, target.a_rot)
                          for p, o in zip(positions, orientations)]
        self.planned.append(np.array([v.position for v in self._vias]).reshape(-1, 3))
        return self.tracked

    def passed(self, position: np.ndarray, quat: np.ndarray) -> tuple[DSAction, float] | None:
        """If the hand at ``position`` (3,) m, ``quat`` (4,) wxyz has reached the current via: the
        next leg's DS and the share of its velocity to start from (the one closest to the current
        leg's velocity), taken as soon as that jumps by at most ``HANDOVER_M_S``, else within
        ``PASS_M[0]``; else None."""
        if not self._vias:
            return None
        via = self._vias[0]
        distance, angle = pose_error_norms(via.position, via.orientation, position, quat)
        if angle > PASS_RAD or distance > PASS_M[1]:
            return None
        nxt = self._vias[1] if len(self._vias) > 1 else self._target
        here = np.asarray(position, dtype=float)
        now_v = -via.a_pos * (via.position - here)    # (3,) m/s: the current leg's desired velocity
        next_v = -nxt.a_pos * (nxt.position - here)   # the next leg's, unramped
        next_speed = float(np.linalg.norm(next_v))
        # the share of the next velocity closest to the current one: its projection (none on a turn past 90°)
        share = max(0.0, float(now_v @ next_v)) / next_speed ** 2 if next_speed > 1e-9 else 1.0
        jump = float(np.linalg.norm(now_v - share * next_v))
        if distance > PASS_M[0] and jump > HANDOVER_M_S:
            return None
        self._vias.pop(0)
        return self.tracked, min(share, 1.0)
