"""What acts at the simulated iiwa's end-effector point besides its motors: the wrench others apply (the
simulated person, a viewer's drag), the weight of an item hanging on the hand, and the payload the arm's
own load model assumes. The force acts on the last link through ``xfrc_applied``, its moment shifted from
the EE point to the link's centre of mass, redone before every physics step."""

from __future__ import annotations

import numpy as np

from nudgebot.errors import NudgebotError

__all__ = ["HandForces"]


class HandForces:
    """``gravity_m_s2`` the model's; ``ee_pos`` (3,) world, ``com`` (3,) the last link's centre of mass and
    ``xfrc`` (6,) its xfrc_applied: views of MjData."""

    def __init__(self, gravity_m_s2: float, ee_pos: np.ndarray, com: np.ndarray, xfrc: np.ndarray) -> None:
        self._gravity_m_s2 = gravity_m_s2
        self._ee_pos, self._com, self._xfrc = ee_pos, com, xfrc
        self.ext = np.zeros(6)  # (6,) [f N, m N·m] world, at the EE point
        self.active = False  # a nonzero ext is applied
        self.payload_n = 0.0  # N: the weight the command carries and the estimate leaves out (set_payload)
        self.load_n = 0.0  # N: the weight that hangs on the hand in the physics (set_hand_load)

    payload_kg = property(lambda self: self.payload_n / self._gravity_m_s2, doc="kg, as set_payload set it.")
    hand_load_kg = property(lambda self: self.load_n / self._gravity_m_s2, doc="kg, as set_hand_load set it.")

    def set_payload(self, mass_kg: float) -> None:
        self.payload_n = _weight_n(mass_kg, self._gravity_m_s2, "set_payload")

    def set_hand_load(self, mass_kg: float) -> None:
        self.load_n = _weight_n(mass_kg, self._gravity_m_s2, "set_hand_load")

    def apply(self, wrench_world: np.ndarray) -> bool:
        """Hold (6,) [f N, m N·m] world at the EE point until changed; returns whether it is nonzero."""
        ext = self.ext
        ext[:] = wrench_world
        self.settle()
        if not self.active:
            self._xfrc[:] = 0.0
        return self.active

    def settle(self) -> None:
        """``ext`` was written in place (by compiled periods): whether it is applied follows it."""
        self.active = any(self.ext.tolist())

    def clear(self) -> None:
        self.ext[:] = 0.0
        self.active = False
        self._xfrc[:] = 0.0

    def exact(self) -> np.ndarray:
        """(6,) the external wrench at the EE with the item's weight beyond what the load model carries."""
        exact = self.ext.copy()
        exact[2] += self.payload_n - self.load_n
        return exact

    def push(self) -> None:
        """xfrc_applied on the last link: the EE-point force, moment shifted to the CoM."""
        fx, fy, fz, tx, ty, tz = self.ext.tolist()
        fz -= self.load_n  # the item hanging on the hand
        px, py, pz = self._ee_pos.tolist()
        cx, cy, cz = self._com.tolist()
        rx, ry, rz = px - cx, py - cy, pz - cz
        self._xfrc[:] = (fx, fy, fz, tx + ry * fz - rz * fy, ty + rz * fx - rx * fz, tz + rx * fy - ry * fx)


def _weight_n(mass_kg: float, gravity_m_s2: float, what: str) -> float:
    """The weight (N) of ``mass_kg``, checked to be a number of kg within the iiwa14's payload (0..14)."""
    if isinstance(mass_kg, bool) or not isinstance(mass_kg, (int, float)) or not 0.0 <= mass_kg <= 14.0:
        raise NudgebotError(f"MujocoRobot.{what}: expected a mass in kg within 0..14 (the iiwa14's payload), "
                            f"got {mass_kg!r}")
    return float(mass_kg) * gravity_m_s2
