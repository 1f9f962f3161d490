"""The FR3 command's torque shaping compiled (numba, cached on disk): the whole of
:mod:`nudgebot.robot.franka.safety`'s order for one wrench command, in one call per cycle::

    τ_w = Jᵀ saturate(w);  τ = rate_limit(clip(limits(τ_w + τ_extra, q, q̇)), τ_previous)

The plain-float functions of :mod:`nudgebot.robot.franka.safety` are the reference it is tested against.
``limits`` (7, 7) (:func:`limit_rows`): the rows of :class:`~nudgebot.robot.franka.safety.LimitBands`
(lower and upper soft limit rad, limit stiffness N·m/rad, soft speed rad/s, speed damping N·m·s/rad,
torque limit N·m), then (band width rad, η9, max force N, max moment N·m, max torque step N·m, 0, 0):
one array, since each argument of a compiled call costs its dispatch."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from nudgebot.robot.franka.safety import LimitBands

__all__ = ["limit_rows", "shape_wrench_command"]


def limit_rows(bands: LimitBands, max_force_n: float, max_moment_nm: float, max_step_nm: float) -> np.ndarray:
    """The kernel's ``limits`` (7, 7) from :class:`LimitBands`, the wrench's bounds and the rate limit's step."""
    return np.array([bands.lower_soft_rad, bands.upper_soft_rad, bands.limit_stiffness_nm_rad,
                     bands.speed_soft_rad_s, bands.speed_damping_nms_rad, bands.torque_limit_nm,
                     [bands.margin_rad, bands.limit_resistance, max_force_n, max_moment_nm, max_step_nm, 0.0, 0.0]],
                    dtype=float)


@njit(cache=True, error_model="numpy", inline="always")
def _scale(x, y, z, limit):
    """The factor that brings (x, y, z) down to norm ``limit`` if longer, else 1."""
    norm = math.sqrt(x * x + y * y + z * z)
    return 1.0 if norm <= limit else limit / norm


@njit(cache=True, error_model="numpy")
def shape_wrench_command(wrench, read, jac_t, extra, previous, limits, tau_wrench, tau):
    """Fill ``tau_wrench`` (7,) N·m with Jᵀ w, w the wrench (6,) [f N, m N·m] base frame with its force and
    its moment bounded (``limits``' last row), and ``tau`` (7,) N·m with the command: τ_w + ``extra`` (7,),
    the joint-limit resistance (η9) and springs in the band before each limit and the speed dampers (q
    (7,) rad and q̇ (7,) rad/s: ``read[:14]``), clipped to the torque limits, then moved at most the step
    from ``previous`` (7,). jac_t (7, 6) Jᵀ. Returns whether the limits clipped or the rate limit held any
    joint."""
    bands = limits
    margin, keep, max_force, max_moment, max_step = limits[6, 0], limits[6, 1], limits[6, 2], limits[6, 3], limits[6, 4]
    f = _scale(wrench[0], wrench[1], wrench[2], max_force)
    m = _scale(wrench[3], wrench[4], wrench[5], max_moment)
    w0, w1, w2 = wrench[0] * f, wrench[1] * f, wrench[2] * f
    w3, w4, w5 = wrench[3] * m, wrench[4] * m, wrench[5] * m
    limited = False
    for j in range(7):
        tw = (jac_t[j, 0] * w0 + jac_t[j, 1] * w1 + jac_t[j, 2] * w2 + jac_t[j, 3] * w3 + jac_t[j, 4] * w4
              + jac_t[j, 5] * w5)
        tau_wrench[j] = tw
        t = tw + extra[j]
        qj, lo, hi, k_limit = read[j], bands[0, j], bands[1, j], bands[2, j]
        if qj < lo or qj > hi:
            depth = 0.0  # the resistance: of a torque driving deeper into the band, 1 − (1 − η9) s remains
            if t > 0.0 and qj > hi:
                depth = (qj - hi) / margin
            elif t < 0.0 and qj < lo:
                depth = (lo - qj) / margin
            t += -(1.0 - keep) * (depth if depth < 1.0 else 1.0) * t
            t += k_limit * ((lo if qj < lo else hi) - qj)
        v, speed_soft, k_speed = read[7 + j], bands[3, j], bands[4, j]
        if v > speed_soft:
            t -= k_speed * (v - speed_soft)
        elif v < -speed_soft:
            t -= k_speed * (v + speed_soft)
        tau_max = bands[5, j]
        if t > tau_max:
            t, limited = tau_max, True
        elif t < -tau_max:
            t, limited = -tau_max, True
        p = previous[j]
        if t > p + max_step:
            t, limited = p + max_step, True
        elif t < p - max_step:
            t, limited = p - max_step, True
        tau[j] = t
    return limited
