"""The external torque an arm's own model cannot explain: a momentum observer less a friction band.

One per arm (the FR3 on libfranka's model, the simulated iiwa on MuJoCo's): each control period,
:meth:`ContactEstimate.update` steps the observer (:mod:`nudgebot.robot.momentum_observer`) and the
lagged friction band (:mod:`nudgebot.robot.friction`) and keeps two joint torques: the residual less
any known external torque (a payload's weight) — what friction and a person exert together, which
``nudgebot calibrate`` fits — and the part of it friction cannot explain, which :meth:`wrench` maps to
the end effector.
"""

from __future__ import annotations

import numpy as np

from nudgebot.errors import NudgebotError
from nudgebot.robot import friction_kernel
from nudgebot.robot.friction import JointFriction
from nudgebot.robot.momentum_observer import MomentumObserverConfig, external_wrench

__all__ = ["ContactEstimate"]


class ContactEstimate:
    """State: the observer's (p̂, r, the previous M), the lagged band, and the last residuals (n,) N·m, stepped
    by one compiled call per period (:func:`nudgebot.robot.friction_kernel.contact_step`; the reference is
    :class:`~nudgebot.robot.momentum_observer.MomentumObserver` and :class:`~nudgebot.robot.friction.FrictionBand`)."""

    def __init__(self, friction: JointFriction, config: MomentumObserverConfig = MomentumObserverConfig()) -> None:
        self.config = config
        n = friction.n_joints
        self._gain = float(config.gain_per_s)
        self._friction = friction_kernel.friction_rows(friction)
        self._p_hat = np.zeros(n)  # (n,) N·m·s
        self._residual = np.zeros(n)  # (n,) N·m, the observer's r
        self._mass_prev = np.zeros((n, n))  # (n, n) kg·m²
        self._band = np.zeros((2, n))  # (2, n) N·m, the lagged (lo, hi)
        self._flags = np.zeros(2)  # observer started, band started
        self._no_known = np.zeros(n)
        self._raw = np.zeros(n)  # (n,) N·m, residual less the known external torque
        self._external = np.zeros(n)  # (n,) N·m, what the band cannot explain
        self._step = friction_kernel.contact_step

    residual = property(lambda self: self._raw.copy(),
                        doc="(n,) N·m: the observer's residual less the known external torque, before the band.")
    external = property(lambda self: self._external.copy(), doc="(n,) N·m: the part friction cannot explain.")

    def kernel_state(self) -> tuple:
        """The arguments of :func:`~nudgebot.robot.friction_kernel.contact_step` from ``gain_per_s`` on but the
        known torque: (K_O 1/s, friction (4, n), p̂, r, the previous M, the band, the flags, the raw and the
        unexplained torque), the live arrays, for a caller that steps them in its own compiled loop."""
        return (self._gain, self._friction, self._p_hat, self._residual, self._mass_prev, self._band, self._flags,
                self._raw, self._external)

    def reset(self) -> None:
        """The arm jumped (a teleport, a long gap): the observer and the band restart from the next state."""
        self._flags[:] = 0.0
        self._residual.fill(0.0)
        self._raw.fill(0.0)
        self._external.fill(0.0)

    def restarts_after(self, dt_s: float) -> bool:
        """A gap of ``dt_s`` s is too long for the observer's forward Euler (``K_O dt ≥ 1``)."""
        return dt_s * self._gain >= 1.0

    def update(self, mass: np.ndarray, coriolis: np.ndarray, gravity: np.ndarray, tau: np.ndarray, qd: np.ndarray,
               dt_s: float, known_external: np.ndarray | None = None) -> None:
        """One sample: M (n, n) kg·m², C q̇ (n,) N·m, g (n,) N·m, the torque on the links τ (n,) N·m, q̇ (n,)
        rad/s, all of the same instant, and the time since the previous sample dt_s (s), as
        :meth:`MomentumObserver.update` takes them; ``known_external`` (n,) N·m: an external torque the model
        knows (a payload's weight, ``Jᵀ [0, 0, −m g]``), left out."""
        known = self._no_known if known_external is None else known_external
        status = self._step(mass, coriolis, gravity, tau, qd, dt_s, self._gain, known, known_external is not None,
                            self._friction, self._p_hat, self._residual, self._mass_prev, self._band, self._flags,
                            self._raw, self._external)
        if status != friction_kernel.OK:
            raise NudgebotError(f"MomentumObserver.update: expected 0 < K_O·dt < 1, got K_O = {self._gain} 1/s, "
                                f"dt = {dt_s!r} s")

    def wrench(self, jacobian: np.ndarray) -> np.ndarray:
        """(6,) [f N, m N·m] at the EE point whose joint torques Jᵀ w best match the unexplained torque;
        ``jacobian`` (6, n) [linear; angular] at the EE point, the wrench in its axes (compiled:
        :func:`~nudgebot.robot.friction_kernel.external_wrench_into`)."""
        wrench = np.empty(6)
        if friction_kernel.external_wrench_into(jacobian, self._external, self.config.wrench_damping,
                                                wrench) != friction_kernel.OK:
            return external_wrench(jacobian, self._external, self.config.wrench_damping)  # a singular pose, λ = 0
        return wrench
