"""The arm's per-period joint arithmetic compiled (numba, cached on disk once per install): the momentum
observer with its lagged friction band, and the friction compensation of the command.

Both arms call these each control period (:class:`nudgebot.robot.contact_estimate.ContactEstimate`, the
iiwa's and the FR3's command). The numpy functions and classes of :mod:`nudgebot.robot.momentum_observer`
and :mod:`nudgebot.robot.friction` are the reference they are tested against.

``friction`` (4, n): the rows Coulomb F_c N·m, viscous F_v N·m·s/rad, margin ε N·m, and (spread s, sticking
speed v_s rad/s, 0, …) (:func:`friction_rows`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from nudgebot.robot.friction import JointFriction

# contact state flags (the ``flags`` (2,) array): the observer and the band have started
OBSERVER_STARTED, BAND_STARTED = 0, 1
OK, BAD_PERIOD = 0, 1


def friction_rows(friction: JointFriction) -> np.ndarray:
    """The kernels' ``friction`` (4, n) from a :class:`~nudgebot.robot.friction.JointFriction`."""
    n = friction.n_joints
    rows = np.zeros((4, max(n, 2)))  # the kernels read n from the joint speeds
    rows[0, :n], rows[1, :n], rows[2, :n] = friction.coulomb_nm, friction.viscous_nms_rad, friction.margin_nm
    rows[3, 0], rows[3, 1] = friction.spread, friction.sticking_rad_s
    return rows


@njit(cache=True, error_model="numpy", inline="always")
def _band(speed_signed, fc, fv, margin, s, v_s):
    """The friction band (lo, hi) N·m of one joint at speed ``speed_signed`` rad/s."""
    speed = abs(speed_signed)
    sliding = math.tanh(speed / v_s)
    m_lo = sliding * (1.0 - s) * fc + (1.0 - s) * fv * speed - (1.0 - sliding) * (1.0 + s) * fc
    m_hi = (1.0 + s) * (fc + fv * speed)
    if speed_signed >= 0.0:
        return -m_hi - margin, -m_lo + margin
    return m_lo - margin, m_hi + margin


@njit(cache=True, error_model="numpy")
def contact_step(mass, coriolis, gravity, tau, qd, dt_s, gain_per_s, known_external, has_known, friction,
                 p_hat, residual, mass_prev, band, flags, raw, external):
    """One observer sample and one step of the lagged band (the reference: ``MomentumObserver.update``,
    ``FrictionBand.update``, ``beyond_band``), the state arrays updated in place:

    mass (n, n) kg·m², coriolis C q̇ (n,), gravity g (n,), tau (n,) N·m, qd (n,) rad/s, dt_s s;
    known_external (n,) N·m, subtracted when ``has_known``; p_hat (n,) N·m·s, residual (n,) N·m,
    mass_prev (n, n), band (2, n) the lagged (lo, hi) N·m, flags (2,); out: raw (n,) the residual less the
    known torque, external (n,) what the band cannot explain. Returns OK or BAD_PERIOD (K_O dt ∉ (0, 1)).
    """
    n = qd.shape[0]
    p = np.empty(n)
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += mass[i, j] * qd[j]
        p[i] = acc
    if flags[OBSERVER_STARTED] == 0.0:
        for i in range(n):
            p_hat[i] = p[i]
            residual[i] = 0.0
            for j in range(n):
                mass_prev[i, j] = mass[i, j]
        flags[OBSERVER_STARTED] = 1.0
    else:
        if not 0.0 < dt_s * gain_per_s < 1.0:
            return BAD_PERIOD
        inv_dt = 1.0 / dt_s
        for i in range(n):
            acc = 0.0
            for j in range(n):
                acc += ((mass[i, j] - mass_prev[i, j]) * inv_dt) * qd[j]
            beta = acc - coriolis[i] - gravity[i] + tau[i] + residual[i]
            p_hat[i] += beta * dt_s
        for i in range(n):
            residual[i] = (p[i] - p_hat[i]) * gain_per_s
            for j in range(n):
                mass_prev[i, j] = mass[i, j]
    s, v_s = friction[3, 0], friction[3, 1]
    if flags[BAND_STARTED] == 0.0:  # the band of a still joint, around the residual's zero start
        for i in range(n):
            band[0, i], band[1, i] = _band(0.0, friction[0, i], friction[1, i], friction[2, i], s, v_s)
        flags[BAND_STARTED] = 1.0
    k = gain_per_s * dt_s
    for i in range(n):
        lo, hi = _band(qd[i], friction[0, i], friction[1, i], friction[2, i], s, v_s)
        band[0, i] += k * (lo - band[0, i])
        band[1, i] += k * (hi - band[1, i])
        r = residual[i] - known_external[i] if has_known else residual[i]
        raw[i] = r
        clipped = band[0, i] if r < band[0, i] else r
        clipped = band[1, i] if clipped > band[1, i] else clipped
        external[i] = r - clipped
    return OK


@njit(cache=True, error_model="numpy")
def add_friction_compensation(qd, qdd_command, friction, breakaway_rad_s2, tau):
    """``tau`` (n,) N·m += (1 − s) F_c (a sign(q̇) + (1 − a) tanh(q̈_c / q̈_b)), a = tanh(|q̇| / v_s) (the
    reference: ``friction_compensation``). qd (n,) rad/s, qdd_command (n,) rad/s²."""
    keep = 1.0 - friction[3, 0]
    if keep <= 0.0:
        return
    v_s = friction[3, 1]
    for i in range(qd.shape[0]):
        sliding = math.tanh(abs(qd[i]) / v_s)
        sign = 1.0 if qd[i] > 0.0 else (-1.0 if qd[i] < 0.0 else 0.0)
        direction = sliding * sign + (1.0 - sliding) * math.tanh(qdd_command[i] / breakaway_rad_s2)
        tau[i] += keep * friction[0, i] * direction


@njit(cache=True, error_model="numpy")
def command_torques(wrench, jacobian, bias, tau_null, tau, tau_command):
    """τ = Jᵀ w + qfrc_bias + τ_null into ``tau`` (n,) N·m, and τ − qfrc_bias (the command the friction
    compensation breaks away toward) into ``tau_command`` (n,). wrench (6,) [N, N·m], jacobian (6, n) world
    [linear; angular], bias and tau_null (n,) N·m."""
    for j in range(tau.shape[0]):
        acc = 0.0
        for r in range(6):
            acc += wrench[r] * jacobian[r, j]
        tau[j] = acc + bias[j] + tau_null[j]
        tau_command[j] = tau[j] - bias[j]


@njit(cache=True, error_model="numpy")
def external_wrench_into(jacobian, tau_ext, damping, out):
    """w = (J Jᵀ + λ I)⁻¹ J τ_ext (6,) into ``out`` by Cholesky (the reference:
    ``momentum_observer.external_wrench``). jacobian (6, n) [linear; angular], tau_ext (n,) N·m. Returns OK,
    or 1 when J Jᵀ + λ I is not positive definite (a singular pose at λ = 0)."""
    n = jacobian.shape[1]
    gram = np.empty((6, 6))
    rhs = np.empty(6)
    for i in range(6):
        acc = 0.0
        for k in range(n):
            acc += jacobian[i, k] * tau_ext[k]
        rhs[i] = acc
        for j in range(i + 1):
            acc = 0.0
            for k in range(n):
                acc += jacobian[i, k] * jacobian[j, k]
            gram[i, j] = acc
        gram[i, i] += damping
    lower = np.zeros((6, 6))
    for j in range(6):
        d = gram[j, j]
        for k in range(j):
            d -= lower[j, k] * lower[j, k]
        if not d > 0.0:
            return 1
        lower[j, j] = math.sqrt(d)
        for i in range(j + 1, 6):
            s = gram[i, j]
            for k in range(j):
                s -= lower[i, k] * lower[j, k]
            lower[i, j] = s / lower[j, j]
    y = np.empty(6)
    for i in range(6):  # L y = J τ, then Lᵀ w = y
        s = rhs[i]
        for k in range(i):
            s -= lower[i, k] * y[k]
        y[i] = s / lower[i, i]
    for i in range(5, -1, -1):
        s = y[i]
        for k in range(i + 1, 6):
            s -= lower[k, i] * out[k]
        out[i] = s / lower[i, i]
    return OK
