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

from nudgebot.robot.friction import FrictionBand, JointFriction
from nudgebot.robot.momentum_observer import MomentumObserver, MomentumObserverConfig, external_wrench

__all__ = ["ContactEstimate"]


class ContactEstimate:
    """State: the observer, the lagged band, and the last residuals (n,) N·m."""

    def __init__(self, friction: JointFriction, config: MomentumObserverConfig = MomentumObserverConfig()) -> None:
        self.config = config
        self._observer = MomentumObserver(config, friction.n_joints)
        self._band = FrictionBand(friction, config.gain_per_s)
        self._gain = config.gain_per_s
        self._raw = np.zeros(friction.n_joints)  # (n,) N·m, residual less the known external torque
        self._external = np.zeros(friction.n_joints)  # (n,) N·m, what the band cannot explain

    residual = property(lambda self: self._raw.copy(),
                        doc="(n,) N·m: the observer's residual less the known external torque, before the band.")
    external = property(lambda self: self._external.copy(), doc="(n,) N·m: the part friction cannot explain.")

    def reset(self) -> None:
        """The arm jumped (a teleport, a long gap): the observer and the band restart from the next state."""
        self._observer.reset()
        self._band.reset()
        self._raw.fill(0.0)
        self._external.fill(0.0)

    def restarts_after(self, dt_s: float) -> bool:
        """A gap of ``dt_s`` s is too long for the observer's forward Euler (``K_O dt ≥ 1``)."""
        return dt_s * self._gain >= 1.0

    def update(self, mass: np.ndarray, coriolis: np.ndarray, gravity: np.ndarray, tau: np.ndarray, qd: np.ndarray,
               dt_s: float, known_external: np.ndarray | None = None) -> None:
        """One sample, as :meth:`MomentumObserver.update` takes it; ``known_external`` (n,) N·m: an external
        torque the model knows (a payload's weight, ``Jᵀ [0, 0, −m g]``), left out."""
        residual = self._observer.update(mass, coriolis, gravity, tau, qd, dt_s)
        self._band.update(qd, dt_s)
        raw = self._raw
        if known_external is None:
            raw[:] = residual
        else:
            np.subtract(residual, known_external, out=raw)
        self._external[:] = self._band.external(raw)

    def wrench(self, jacobian: np.ndarray) -> np.ndarray:
        """(6,) [f N, m N·m] at the EE point whose joint torques Jᵀ w best match the unexplained torque;
        ``jacobian`` (6, n) [linear; angular] at the EE point, the wrench in its axes."""
        return external_wrench(jacobian, self._external, self.config.wrench_damping)
