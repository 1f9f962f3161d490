"""Dynamical-system (DS) actions: ``ẋ_d = A d(x, x*)``.

A DS action is a pose attractor ``x* = (p*, q*)`` and a diagonal, negative
definite ``A = diag(A_p, A_p, A_p, A_o, A_o, A_o)`` (paper eq. 1). Its
velocity field drives the end effector exponentially to the attractor.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import NamedTuple

import numpy as np

from nudgebot._checks import finite_vector
from nudgebot.errors import NudgebotError
from nudgebot.geometry import normalize_quat, pose_error

# The paper's hyperparameter table: dynamics range, low/high, 1/s.
A_POS_RANGE = (-0.6, -0.4)
A_ROT_RANGE = (-0.9, -0.6)
A_POS_DEFAULT = -0.5
A_ROT_DEFAULT = -0.75



@dataclass(frozen=True, eq=False)
class DSAction:
    """A linear DS action.

    position: (3,) m, world — the attractor position p*.
    orientation: (4,) wxyz, world — the attractor orientation q* (normalised on construction).
    gains: (6,) 1/s — the diagonal of A, all strictly negative.
    """

    position: np.ndarray
    orientation: np.ndarray
    gains: np.ndarray = field(
        default_factory=lambda: np.array([A_POS_DEFAULT] * 3 + [A_ROT_DEFAULT] * 3)
    )

    def __post_init__(self) -> None:
        position = finite_vector(self.position, 3, "DSAction.position")
        orientation = normalize_quat(finite_vector(self.orientation, 4, "DSAction.orientation"),
                                     "DSAction.orientation")
        gains = finite_vector(self.gains, 6, "DSAction.gains")
        if np.any(gains >= 0.0):
            raise NudgebotError(f"DSAction.gains: expected all < 0 (negative definite A), got {gains.tolist()}")
        self._freeze(position, orientation, gains)

    @classmethod
    def _trusted(cls, position: np.ndarray, orientation: np.ndarray, gains: np.ndarray,
                 packed: np.ndarray | None = None) -> "DSAction":
        """Construct without validation, for arrays the filter has already made valid; ``packed``, if
        given, is the same values in one (13,) array (see :attr:`packed`), from a caller that has it."""
        action = object.__new__(cls)
        action._freeze(position, orientation, gains)
        if packed is not None:
            action.__dict__["packed"] = packed  # where cached_property keeps its value
        return action

    def _freeze(self, position: np.ndarray, orientation: np.ndarray, gains: np.ndarray) -> None:
        position.setflags(write=False)
        orientation.setflags(write=False)
        gains.setflags(write=False)
        fields = self.__dict__  # frozen dataclass: set the fields beneath its __setattr__
        fields["position"], fields["orientation"], fields["gains"] = position, orientation, gains

    @cached_property
    def packed(self) -> np.ndarray:
        """(13,) the attractor position p* (3) m, orientation q* (4) wxyz and the diagonal of A (6) 1/s in
        one read-only array: the compiled control kernel's ``ds`` (nudgebot.control.kernel), made on first use."""
        packed = np.concatenate((self.position, self.orientation, self.gains))
        packed.setflags(write=False)
        return packed

    @classmethod
    def from_scalar_gains(cls, position, orientation, a_pos: float = A_POS_DEFAULT,
                          a_rot: float = A_ROT_DEFAULT) -> "DSAction":
        """DS action with A = diag(a_pos ×3, a_rot ×3)."""
        return cls(position, orientation, np.array([a_pos] * 3 + [a_rot] * 3, dtype=float))

    @property
    def a_pos(self) -> float:
        """Translational rate A_p, 1/s (mean of the first three diagonal entries)."""
        return float(np.mean(self.gains[:3]))

    @property
    def a_rot(self) -> float:
        """Rotational rate A_o, 1/s (mean of the last three diagonal entries)."""
        return float(np.mean(self.gains[3:]))

    def velocity(self, position, orientation) -> np.ndarray:
        """Desired twist (6,) [m/s, rad/s] world at pose (position (3,), orientation (4,) wxyz)."""
        position = finite_vector(position, 3, "pose position")
        orientation = normalize_quat(finite_vector(orientation, 4, "pose orientation"), "pose orientation")
        return self.gains * pose_error(position, orientation, self.position, self.orientation)

    def same_attractor(self, other: "DSAction", tolerance: float = 1e-9) -> bool:
        """The same attractor pose (the gains aside): positions within ``tolerance`` m, orientations
        within ``tolerance`` of each other as rotations (q and −q are one)."""
        return (bool(np.all(np.abs(self.position - other.position) <= tolerance))
                and 1.0 - abs(float(np.dot(self.orientation, other.orientation))) <= tolerance)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, DSAction):
            return NotImplemented
        return (np.array_equal(self.position, other.position)
                and np.array_equal(self.orientation, other.orientation)
                and np.array_equal(self.gains, other.gains))

    def __hash__(self) -> int:
        return hash((self.position.tobytes(), self.orientation.tobytes(), self.gains.tobytes()))


def ds_velocity(position: np.ndarray, quat: np.ndarray, attractor_position: np.ndarray,
                attractor_quat: np.ndarray, a_pos: np.ndarray, a_rot: np.ndarray) -> np.ndarray:
    """Batched DS field: one pose against N attractors (or N poses against N).

    position (3,) or (N, 3) m world; quat (4,) or (N, 4) wxyz world;
    attractor_position (N, 3); attractor_quat (N, 4); a_pos, a_rot (N,) 1/s.
    Returns (N, 6) twists [m/s, rad/s] world. No validation: the hot path.
    """
    error = pose_error(position, quat, attractor_position, attractor_quat)  # (N, 6)
    out = np.empty_like(error)
    np.multiply(error[:, :3], a_pos[:, None], out=out[:, :3])
    np.multiply(error[:, 3:], a_rot[:, None], out=out[:, 3:])
    return out


# How far one radian of attractor orientation counts against metres of attractor position when an
# estimate is mapped to its nearest action (docs/design.md "Foundations").
ROTATION_WEIGHT_M_PER_RAD = 0.1


def rotation_term_scale(rotation_weight_m_per_rad: float = ROTATION_WEIGHT_M_PER_RAD) -> float:
    """k, m², in the rotation term k·(1 − |⟨q, q'⟩|) of :func:`pose_distance_sq`: for unit quaternions
    (w · 2‖q − ±q'‖)² = 8 w² (1 − |⟨q, q'⟩|)."""
    return 8.0 * rotation_weight_m_per_rad**2

def pose_distance_sq(position: np.ndarray, orientation: np.ndarray, other_position: np.ndarray,
                     other_orientation: np.ndarray,
                     rotation_weight_m_per_rad: float = ROTATION_WEIGHT_M_PER_RAD) -> np.ndarray:
    """Squared pose distance, m²: ‖Δp‖² + (w · 2‖q − ±q'‖)², the chord 2‖q − ±q'‖ ≈ the angle.

    Broadcasts over leading axes: (..., 3), (..., 4) against (..., 3), (..., 4).
    The paper's argmin ‖x*ᵢ − x̂*‖ with rotation weighted by ``w`` metres per radian.
    """
    dp = np.asarray(position, dtype=float) - np.asarray(other_position, dtype=float)
    dot = np.abs(np.sum(np.asarray(orientation, dtype=float) * np.asarray(other_orientation, dtype=float), axis=-1))
    return np.sum(dp * dp, axis=-1) + rotation_term_scale(rotation_weight_m_per_rad) * np.maximum(1.0 - dot, 0.0)

class DSActionSet(NamedTuple):
    """The dictionary's DS actions as arrays, for the particle filter.

    position (K, 3) m world; orientation (K, 4) wxyz world; a_pos, a_rot (K,) 1/s.
    """

    position: np.ndarray
    orientation: np.ndarray
    a_pos: np.ndarray
    a_rot: np.ndarray

    def __len__(self) -> int:  # type: ignore[override]
        return self.position.shape[0]
