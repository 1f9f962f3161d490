"""The Franka Hand (the FR3's gripper) through pylibfranka: open, grasp, read the width.

Each command blocks until the fingers stop (libfranka's gripper commands are synchronous), so it
belongs between motions or in a thread of its own, never in the 1 kHz control loop.
"""

from __future__ import annotations

from nudgebot._checks import check_positive
from nudgebot.errors import NudgebotError
from nudgebot.robot.franka.lib import import_pylibfranka, one_line_cause

__all__ = ["FrankaHand"]


class FrankaHand:
    """The Franka Hand of the FR3 at ``host``; ``connect()`` first (or use it as a context manager)."""

    def __init__(self, host: str) -> None:
        if not isinstance(host, str) or not host:
            raise NudgebotError(f"FrankaHand: expected the robot's host (its address) as a non-empty string, "
                                f"got {host!r}")
        self.host = host
        self._gripper = None

    def connect(self) -> None:
        """Connect to the hand; idempotent."""
        if self._gripper is not None:
            return
        lib = import_pylibfranka()
        try:
            self._gripper = lib.Gripper(self.host)
        except Exception as exc:
            raise NudgebotError(f"FrankaHand: cannot connect to {self.host}: {one_line_cause(exc)}") from None

    def disconnect(self) -> None:
        self._gripper = None

    @property
    def max_width_m(self) -> float:
        """The widest the fingers open, m (from the hand's state)."""
        return float(self._call("reading the state", "read_once").max_width)

    @property
    def width_m(self) -> float:
        """The distance between the fingers now, m."""
        return float(self._call("reading the state", "read_once").width)

    @property
    def is_grasped(self) -> bool:
        """Whether the hand holds an object (the last grasp succeeded and it has not slipped)."""
        return bool(self._call("reading the state", "read_once").is_grasped)

    def open(self, width_m: float | None = None, speed_m_s: float = 0.05) -> bool:
        """Move the fingers to ``width_m`` (None: fully open) at ``speed_m_s``, no force control; True
        once there."""
        check_positive("FrankaHand.open", speed_m_s=speed_m_s)
        width = self.max_width_m if width_m is None else width_m
        if not 0.0 <= width <= self.max_width_m:
            raise NudgebotError(f"FrankaHand.open: expected 0 <= width_m <= {self.max_width_m:.3f} m, got {width!r}")
        return bool(self._call("opening", "move", float(width), float(speed_m_s)))

    def grasp(self, width_m: float, force_n: float = 20.0, speed_m_s: float = 0.05,
              tolerance_m: float = 0.005) -> bool:
        """Close on an object ``width_m`` wide with ``force_n``; True if the fingers stopped within
        ``tolerance_m`` of that width (an object is held)."""
        check_positive("FrankaHand.grasp", force_n=force_n, speed_m_s=speed_m_s, tolerance_m=tolerance_m)
        if not 0.0 <= width_m <= self.max_width_m:
            raise NudgebotError(f"FrankaHand.grasp: expected 0 <= width_m <= {self.max_width_m:.3f} m, "
                                f"got {width_m!r}")
        return bool(self._call("grasping", "grasp", float(width_m), float(speed_m_s), float(force_n),
                               float(tolerance_m), float(tolerance_m)))

    def _call(self, what: str, name: str, *args: float):
        if self._gripper is None:
            raise NudgebotError(f"FrankaHand at {self.host} is not connected: call connect() first")
        try:
            return getattr(self._gripper, name)(*args)
        except Exception as exc:
            raise NudgebotError(f"FrankaHand at {self.host}: libfranka error while {what}: "
                                f"{one_line_cause(exc)}") from None

    def __enter__(self) -> "FrankaHand":
        self.connect()
        return self

    def __exit__(self, *exc: object) -> None:
        self.disconnect()
