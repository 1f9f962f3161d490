"""The generalised-momentum observer (De Luca): external joint torques from the arm's own model.

For an arm that does not estimate its external wrench itself (libfranka's ``O_F_ext_hat_K`` on a
real FR3; franky-sim reports zeros). With the generalised momentum ``p = M(q) q̇`` the dynamics
``M q̈ + C(q, q̇) q̇ + g(q) = τ + τ_ext`` become (``Ṁ = C + Cᵀ``)::

    ṗ = τ + Cᵀ(q, q̇) q̇ − g(q) + τ_ext

and the observer, with the residual ``r = K_O (p − p̂)``::

    p̂̇ = τ + Cᵀ q̇ − g + r        ⇒   ṙ = K_O (τ_ext − r)

so ``r`` follows ``τ_ext`` as a first-order lag of time constant ``1/K_O``, with no joint
acceleration needed. libfranka's model gives ``C q̇`` (``coriolis``), not ``Cᵀ q̇``; the identity
``Cᵀ q̇ = Ṁ q̇ − C q̇`` supplies it, with ``Ṁ`` the finite difference of ``M`` between consecutive
samples (first order in the period; ``Ṁ q̇`` is quadratic in the joint speeds, so the error is
small at the speeds a person pushes with, and zero at rest). Discretised with forward Euler over
the measured period ``dt``: stable and without overshoot for ``K_O dt < 1``.

``τ`` is the torque that acts on the links besides the external one: a torque-sensing arm's
measured joint torques (``tau_J``), or the commanded torque plus the gravity the robot adds.
Unmodelled joint friction shows up in ``r`` as an external torque.

:func:`external_wrench` maps ``r`` to the end-effector wrench by the pseudo-inverse of ``Jᵀ``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nudgebot._checks import check_nonnegative, positive_fields
from nudgebot.errors import NudgebotError

__all__ = ["MomentumObserver", "MomentumObserverConfig", "external_wrench"]


@dataclass(frozen=True)
class MomentumObserverConfig:
    """gain_per_s: K_O, 1/s, the residual's bandwidth (time constant 1/K_O; K_O dt < 1 needed);
    wrench_damping: λ, added to J Jᵀ ([m², m]) before the wrench is solved, so a near-singular
    pose cannot turn small joint torques into a large wrench."""

    gain_per_s: float = 50.0
    wrench_damping: float = 1e-6

    def __post_init__(self) -> None:
        positive_fields(self, "gain_per_s")
        check_nonnegative("MomentumObserverConfig", wrench_damping=self.wrench_damping)


class MomentumObserver:
    """The observer's state: ``p̂`` (7,) N·m·s and the residual ``r`` (7,) N·m, in preallocated
    arrays (one :meth:`update` per control period, about ten numpy calls)."""

    def __init__(self, config: MomentumObserverConfig = MomentumObserverConfig(), n_joints: int = 7) -> None:
        if not isinstance(config, MomentumObserverConfig):
            raise NudgebotError(f"config must be a MomentumObserverConfig, got {type(config).__name__}")
        self.config = config
        self._gain = float(config.gain_per_s)
        n = int(n_joints)
        self._p_hat = np.zeros(n)  # (n,) N·m·s, the estimated momentum
        self._residual = np.zeros(n)  # (n,) N·m, r ≈ τ_ext
        self._p = np.zeros(n)  # (n,) N·m·s, M q̇ of the latest sample
        self._mass_prev = np.zeros((n, n))  # (n, n) kg·m², M of the previous sample
        self._mass_dot = np.zeros((n, n))  # (n, n) kg·m²/s, Ṁ by finite difference
        self._beta = np.zeros(n)  # (n,) N·m, τ + Cᵀ q̇ − g + r
        self._work = np.zeros(n)  # (n,)
        self._started = False

    residual = property(lambda self: self._residual.copy(), doc="r (7,) N·m ≈ τ_ext, a copy.")

    def reset(self) -> None:
        """Forget the state: the next :meth:`update` starts the observer from ``p̂ = M q̇``, ``r = 0``."""
        self._started = False
        self._residual.fill(0.0)

    def update(self, mass: np.ndarray, coriolis: np.ndarray, gravity: np.ndarray, tau: np.ndarray,
               qd: np.ndarray, dt_s: float) -> np.ndarray:
        """One sample: M (7, 7) kg·m², C q̇ (7,) N·m, g (7,) N·m, the torque on the links τ (7,) N·m,
        q̇ (7,) rad/s, all of the same instant, and the time since the previous sample dt_s (s).

        Returns the residual r (7,) N·m (the observer's own buffer: read it, do not keep it).
        """
        p = self._p
        np.dot(mass, qd, out=p)
        if not self._started:
            self._p_hat[:] = p
            self._mass_prev[:] = mass
            self._residual.fill(0.0)
            self._started = True
            return self._residual
        if not 0.0 < dt_s * self._gain < 1.0:
            raise NudgebotError(f"MomentumObserver.update: expected 0 < K_O·dt < 1, got K_O = {self._gain} 1/s, "
                                f"dt = {dt_s!r} s")
        # Cᵀ q̇ = Ṁ q̇ − C q̇, Ṁ ≈ (M − M_prev) / dt
        mass_dot = self._mass_dot
        np.subtract(mass, self._mass_prev, out=mass_dot)
        mass_dot *= 1.0 / dt_s
        beta = self._beta
        np.dot(mass_dot, qd, out=beta)
        beta -= coriolis
        beta -= gravity
        beta += tau
        beta += self._residual
        beta *= dt_s
        self._p_hat += beta
        np.subtract(p, self._p_hat, out=self._work)
        np.multiply(self._work, self._gain, out=self._residual)
        self._mass_prev[:] = mass
        return self._residual


def external_wrench(jacobian: np.ndarray, tau_ext: np.ndarray, damping: float = 1e-6) -> np.ndarray:
    """The wrench w (6,) [f N, m N·m] at the EE point whose joint torques Jᵀ w best match τ_ext (7,) N·m:
    ``w = (J Jᵀ + λ I)⁻¹ J τ_ext`` — the pseudo-inverse of Jᵀ for λ = 0.

    jacobian (6, 7) [linear; angular] at the EE point, the wrench in the same axes. Torques that
    lie in J's null space (the elbow's self-motion) exert no wrench at the EE and drop out.
    """
    gram = jacobian @ jacobian.T  # (6, 6)
    if damping:
        gram[np.diag_indices(6)] += damping
    return np.linalg.solve(gram, jacobian @ tau_ext)
