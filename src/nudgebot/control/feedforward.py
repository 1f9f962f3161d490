"""Feed-forward of the DS's own acceleration (docs/design.md "Free motion tracks its DS").

The paper's law is damping only, ``wrench = c D(c) (ẋ_d − ẋ)``: it pushes only
once the arm lags behind ``ẋ_d``, and the arm's anisotropic inertia turns that
push partly sideways. On the iiwa a 30 cm move then shows a tracking error
several times the confidence tolerance, with nobody touching it (figures in
docs/design.md). Adding the wrench that gives the end effector the acceleration
the DS asks for removes that lag at its source::

    ẍ_d = s A ẋ + ṡ A d(x, x*)        (d/dt of s A d(x, x*); d(·)/dt ≈ ẋ, exact for translation)
    wrench_ff = c Λ(q) ẍ_d            (per block: c_p on the force rows, c_o on the moment rows)

``s`` is the soft start's factor on ``ẋ_d`` and ``ṡ`` its rate. The term uses the
*measured* twist, so with ``A`` negative it opposes motion, like a light extra
damping; scaled by ``c`` it vanishes as the person takes over. ``Λ`` is the
operational-space inertia from the arm (``Robot.task_inertia``), regularised so a
near-singular pose cannot ask for a large wrench.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from nudgebot.errors import NudgebotError

# added to Λ⁻¹ before inverting (1/kg, 1/(kg·m²)): no direction of Λ exceeds 1/this, 500 kg or kg·m²
# (at the rest pose the heaviest direction is 16 kg: the bias there is 3 %)
INERTIA_REGULARISATION = 2e-3


def regularised_inertia(inverse_inertia: np.ndarray) -> np.ndarray:
    """Λ (6, 6) from Λ⁻¹ = J M⁻¹ Jᵀ (6, 6), world [lin; ang]: (Λ⁻¹ + ε I)⁻¹, symmetric."""
    inverse_inertia = np.asarray(inverse_inertia, dtype=float)
    if inverse_inertia.shape != (6, 6) or not np.all(np.isfinite(inverse_inertia)):
        raise NudgebotError(f"regularised_inertia: expected a finite (6, 6) J M⁻¹ Jᵀ, got shape "
                            f"{inverse_inertia.shape}")
    inertia = np.linalg.inv(inverse_inertia + INERTIA_REGULARISATION * np.eye(6))
    return 0.5 * (inertia + inertia.T)


def desired_acceleration(twist: Sequence[float], unramped: Sequence[float], gains: Sequence[float],
                         ramp: float, ramp_rate_per_s: float) -> list[float]:
    """ẍ_d = s A ẋ + ṡ A d: 6 floats [m/s², rad/s²] world.

    twist: the measured twist ẋ, 6 floats [m/s, rad/s]; unramped: A d(x, x*) before the soft start,
    6 floats; gains: the diagonal of A, 6 floats 1/s; ramp: s in [0, 1]; ramp_rate_per_s: ṡ (0 once
    the soft start is over).
    """
    return [ramp * g * v + ramp_rate_per_s * u for g, v, u in zip(gains, twist, unramped)]


def feedforward_wrench(inertia: np.ndarray, acceleration: Sequence[float], c_trans: float,
                       c_rot: float) -> list[float]:
    """c Λ ẍ_d: 6 floats [N, N·m] world. inertia: Λ (6, 6); acceleration: 6 floats [m/s², rad/s²];
    c_trans, c_rot: the confidence of each block, in [0, 1]."""
    fx, fy, fz, mx, my, mz = inertia.dot(acceleration).tolist()
    return [c_trans * fx, c_trans * fy, c_trans * fz, c_rot * mx, c_rot * my, c_rot * mz]
