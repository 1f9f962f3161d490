"""Joint friction as a band of torques, and the part of an observer's residual it cannot explain.

A momentum observer (:mod:`nudgebot.robot.momentum_observer`) reads every torque its model leaves out
as external: a real joint's friction above all. Friction is not one number at rest: a still joint holds
anything up to its Coulomb friction, so the model here is a *band* per joint of the torques friction
may exert at joint speed ``q̇`` (N·m, on the links, opposing the motion)::

    τ_f = −sign(q̇) · m,   m ∈ [m_lo, m_hi]
    a   = tanh(|q̇| / v_s)                          (0 at rest, → 1 once the joint slides)
    m_lo = a · (1 − s) F_c + (1 − s) F_v |q̇| − (1 − a) (1 + s) F_c
    m_hi = (1 + s) (F_c + F_v |q̇|)

with Coulomb friction ``F_c`` and viscous friction ``F_v`` per joint, a relative spread ``s`` (the
identification's uncertainty) and the sticking speed ``v_s``; at rest the band is ``±(1 + s) F_c``, in
sliding ``−sign(q̇) [(1 − s), (1 + s)] (F_c + F_v |q̇|)``. A margin ``ε`` per joint widens it for what
else the model gets wrong (rotor inertia, the observer's finite differences).

The external torque is then the smallest one friction cannot explain: ``r − clip(r, lo, hi)``. The
observer's residual follows the torques through a first-order lag (``ṙ = K_O (τ − r)``); the band's
bounds go through the same lag (:class:`FrictionBand`), and since that filter is linear and keeps
order, a friction torque inside the band at every instant stays inside the lagged band. A person's
push shows in full once the arm moves under it, and less at most ``(1 + s) F_c + ε`` per joint while
the arm sticks.

:func:`friction_compensation` is the other half: the command adds the Coulomb friction the model is sure of, in
the direction a joint slides or, while it sticks, the direction the controller's torques would move it,
so an arm with friction tracks its DS, and reaches its attractor, as one without would.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nudgebot._checks import check_nonnegative, check_positive
from nudgebot.errors import NudgebotError

__all__ = ["BREAKAWAY_RAD_S2", "FrictionBand", "JointFriction", "beyond_band", "friction_band", "friction_compensation"]

# q̈_b, rad/s²: the command's joint acceleration at which a sticking joint's compensation is 76 % of F_c
BREAKAWAY_RAD_S2 = 0.05


@dataclass(frozen=True)
class JointFriction:
    """A friction model of ``n`` joints: coulomb_nm (n,) N·m, viscous_nms_rad (n,) N·m·s/rad,
    margin_nm (n,) N·m, spread (relative, ≥ 0), sticking_rad_s v_s (rad/s, > 0); source: where the
    numbers come from (an identification file, a data sheet, a simulator's model)."""

    coulomb_nm: tuple[float, ...]
    viscous_nms_rad: tuple[float, ...]
    margin_nm: tuple[float, ...]
    spread: float = 0.2
    sticking_rad_s: float = 0.02
    source: str = ""

    def __post_init__(self) -> None:
        n = len(self.coulomb_nm)
        for name in ("coulomb_nm", "viscous_nms_rad", "margin_nm"):
            values = getattr(self, name)
            if not isinstance(values, tuple) or len(values) != n or n == 0 or not all(
                    isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0
                    for v in values):
                raise NudgebotError(f"JointFriction.{name}: expected {n or 'one or more'} finite numbers >= 0 "
                                    f"(one per joint), got {values!r}")
        check_nonnegative("JointFriction", spread=self.spread)
        check_positive("JointFriction", sticking_rad_s=self.sticking_rad_s)

    @property
    def n_joints(self) -> int:
        return len(self.coulomb_nm)

    @classmethod
    def none(cls, n_joints: int = 7, margin_nm: float = 0.0) -> "JointFriction":
        """No friction: the band is ``±margin_nm`` about zero (an arm whose model is exact)."""
        return cls((0.0,) * n_joints, (0.0,) * n_joints, (float(margin_nm),) * n_joints, 0.0, 1.0, "none")


def friction_band(qd: np.ndarray, friction: JointFriction) -> tuple[np.ndarray, np.ndarray]:
    """The band (lo (n,), hi (n,)) N·m of the torques friction may exert on the links at joint speeds
    ``qd`` (n,) rad/s, margin included (the module's formula)."""
    speed = np.abs(qd)
    fc = np.asarray(friction.coulomb_nm)
    fv = np.asarray(friction.viscous_nms_rad)
    s = friction.spread
    sliding = np.tanh(speed / friction.sticking_rad_s)  # (n,) in [0, 1)
    m_lo = sliding * (1.0 - s) * fc + (1.0 - s) * fv * speed - (1.0 - sliding) * (1.0 + s) * fc
    m_hi = (1.0 + s) * (fc + fv * speed)
    sign = np.where(qd >= 0.0, 1.0, -1.0)
    # τ_f = −sign · m: for q̇ ≥ 0 the band is [−m_hi, −m_lo], for q̇ < 0 it is [m_lo, m_hi]
    lo = np.where(sign > 0.0, -m_hi, m_lo)
    hi = np.where(sign > 0.0, -m_lo, m_hi)
    margin = np.asarray(friction.margin_nm)
    return lo - margin, hi + margin


def friction_compensation(qd: np.ndarray, qdd_command: np.ndarray, friction: JointFriction,
                          breakaway_rad_s2: float = BREAKAWAY_RAD_S2) -> np.ndarray:
    """The joint torques (n,) N·m that cancel the Coulomb friction the model is sure of, ``(1 − s)`` of it
    (zero for a prior of spread ≥ 1), at joint speeds ``qd`` (n,) rad/s::

        (1 − s) F_c (a sign(q̇) + (1 − a) tanh(q̈_c / q̈_b)),   a = tanh(|q̇| / v_s)

    ``qdd_command`` (n,) rad/s²: ``M⁻¹ τ_c``, how the joints would start to move under the controller's
    torques were there no friction. A sliding joint gets its friction back in the direction it moves (a
    person pushing it feels none); a sticking one in the direction the command would move it, fading with
    that acceleration (``q̈_b``: ``breakaway_rad_s2``), so the arm breaks away toward its attractor and
    nothing is added once it is there. Viscous friction is left alone: it only adds to the damping the
    controller has anyway and stops no motion, and cancelling it would take damping away."""
    keep = max(0.0, 1.0 - friction.spread)
    if keep == 0.0:
        return np.zeros_like(qd)
    sliding = np.tanh(np.abs(qd) / friction.sticking_rad_s)
    direction = sliding * np.sign(qd) + (1.0 - sliding) * np.tanh(qdd_command / breakaway_rad_s2)
    return keep * np.asarray(friction.coulomb_nm) * direction


def beyond_band(residual: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """``r − clip(r, lo, hi)`` (n,) N·m: the smallest external torque the band cannot explain (zero
    inside it, the distance to the nearer bound outside)."""
    return residual - np.clip(residual, lo, hi)


class FrictionBand:
    """The friction band of a joint residual, lagged like the residual (gain K_O, 1/s): its state is the
    lagged bounds (n,) N·m. :meth:`external` turns a residual into the torque friction cannot explain."""

    def __init__(self, friction: JointFriction, gain_per_s: float) -> None:
        if not isinstance(friction, JointFriction):
            raise NudgebotError(f"FrictionBand: expected a JointFriction, got {type(friction).__name__}")
        check_positive("FrictionBand", gain_per_s=gain_per_s)
        self.friction = friction
        self._gain = float(gain_per_s)
        n = friction.n_joints
        self._lo = np.zeros(n)  # (n,) N·m, lagged lower bound
        self._hi = np.zeros(n)  # (n,) N·m, lagged upper bound
        self._started = False

    def reset(self) -> None:
        """The residual restarts from zero: so do the lagged bounds (the band of a still arm)."""
        self._started = False

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo (n,), hi (n,)) N·m, copies of the lagged band."""
        return self._lo.copy(), self._hi.copy()

    def update(self, qd: np.ndarray, dt_s: float) -> None:
        """Advance the lagged band by ``dt_s`` s at joint speeds ``qd`` (n,) rad/s (forward Euler, as the
        observer integrates; ``K_O dt < 1``)."""
        lo, hi = friction_band(qd, self.friction)
        if not self._started:
            # the residual starts at zero, the band around it: the band of a still joint, which contains 0
            rest_lo, rest_hi = friction_band(np.zeros_like(qd), self.friction)
            self._lo[:], self._hi[:] = rest_lo, rest_hi
            self._started = True
        k = self._gain * dt_s
        self._lo += k * (lo - self._lo)
        self._hi += k * (hi - self._hi)

    def external(self, residual: np.ndarray) -> np.ndarray:
        """The part (n,) N·m of ``residual`` (n,) N·m the lagged band cannot explain (a new array)."""
        return beyond_band(residual, self._lo, self._hi)
