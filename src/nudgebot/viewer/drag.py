"""The mouse as a hand on the end effector: a bounded, damped spring toward the cursor.

``f = clip(k·(target − p) − b·ṗ, ‖f‖ ≤ f_max)``, world frame, at the end effector.

- ``k = 150 N/m``: a 10 cm drag pulls with 15 N, the force of the scripted
  pushes (``human.push.force_n``), so a mouse correction looks like a scripted one;
- ``b = 30 N·s/m``: a real hand is damped; without it the arm, which goes soft
  while it is being corrected (D(c) falls to 1 N·s/m), overshoots the cursor
  and is still coasting when the mouse lets go;
- ``f_max = 30 N``: far drags feel like a firm push, never a yank.

A drag is a lease: the page re-sends its target several times a second, and a
target not renewed for ``lease_s`` is dropped, so a closed tab or a lost
``/release`` never leaves the robot pushed.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from nudgebot.errors import NudgebotError

# The reach the target is kept in (m, world): a cursor far off the table is clipped to it.
WORKSPACE_MIN = np.array([-0.2, -0.9, -0.05])
WORKSPACE_MAX = np.array([1.0, 0.9, 1.2])


@dataclass(frozen=True)
class DragConfig:
    stiffness_n_m: float = 150.0
    damping_ns_m: float = 30.0
    max_force_n: float = 30.0
    lease_s: float = 1.0

    def __post_init__(self) -> None:
        for name in ("stiffness_n_m", "max_force_n", "lease_s"):
            if not getattr(self, name) > 0.0:
                raise NudgebotError(f"DragConfig.{name}: expected > 0, got {getattr(self, name)!r}")
        if self.damping_ns_m < 0.0:
            raise NudgebotError(f"DragConfig.damping_ns_m: expected >= 0, got {self.damping_ns_m!r}")


def parse_target(value: object) -> np.ndarray:
    """A JSON ``[x, y, z]`` (m, world) as a (3,) array clipped to the workspace; else NudgebotError."""
    if (not isinstance(value, (list, tuple)) or len(value) != 3
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                       for v in value)):
        raise NudgebotError(f"drag target: expected [x, y, z] in metres (three finite numbers), got {value!r}")
    return np.clip(np.array(value, dtype=float), WORKSPACE_MIN, WORKSPACE_MAX)


def drag_force(target: np.ndarray, ee_position: np.ndarray, ee_velocity: np.ndarray,
               config: DragConfig = DragConfig()) -> np.ndarray:
    """(3,) N world: the spring-damper pull toward ``target`` (3,) m, magnitude at most ``max_force_n``."""
    force = config.stiffness_n_m * (target - ee_position) - config.damping_ns_m * ee_velocity
    norm = float(np.linalg.norm(force))
    if norm > config.max_force_n:
        force *= config.max_force_n / norm
    return force


class DragState:
    """The current drag target, shared between HTTP threads (writers) and the sim thread (reader)."""

    def __init__(self, config: DragConfig = DragConfig()) -> None:
        self.config = config
        self._lock = threading.Lock()
        self._target: np.ndarray | None = None
        self._renewed = 0.0

    def set(self, target: Sequence[float] | None) -> None:
        with self._lock:
            self._target = None if target is None else parse_target(list(target))
            self._renewed = time.monotonic()

    def target(self) -> np.ndarray | None:
        """The live target, or None when released or when the lease has run out."""
        with self._lock:
            if self._target is not None and time.monotonic() - self._renewed > self.config.lease_s:
                self._target = None
            return None if self._target is None else self._target.copy()
