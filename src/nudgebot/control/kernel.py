"""The 1 kHz control law as one compiled kernel (numba, cached on disk once per install).

One call per control period: the end effector's state in, then the tracked DS's velocity (ramped in
after a start), the confidence (:mod:`nudgebot.control.confidence`), the impedance law with the
feed-forward of the DS's acceleration (:mod:`nudgebot.control.impedance`,
:mod:`nudgebot.control.feedforward`), and the wrench out. Both arms run it through
:class:`nudgebot.session.controller.CompliantController`. The numpy functions of those modules are
the reference it is tested against.

Array layouts (float64):

- ``ds`` (13,): the attractor position p* (3) m, orientation q* (4) wxyz, the diagonal of A (6) 1/s;
- ``impedance`` (8,): D_low, D_high (translation), D_low, D_high (rotation), rest damping (translation,
  rotation), force and torque limits (:func:`impedance_params`);
- ``limits`` (6,): tolerance, error_ref, ascent per step, for translation then rotation;
- ``monitor`` (8,): the confidence monitor's state (``MONITOR_*`` indices), ``errors`` (2, W) its window
  of tracking errors (m/s, rad/s);
- ``out`` (17,): wrench (6) [N, N·m], desired twist (6) [m/s, rad/s], c, c_p, c_o, g_trans, g_rot.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from nudgebot import geometry

# the plain scalar maths of nudgebot.geometry, compiled into the kernels that call them (one source)
bounded3 = njit(error_model="numpy", inline="always")(geometry.bounded_xyz)
rotation_vector = njit(error_model="numpy", inline="always")(geometry.rotation_vector_wxyz)

# monitor state indices
MONITOR_TRANS_SUM, MONITOR_ROT_SUM, MONITOR_HEAD, MONITOR_C_TRANS, MONITOR_C_ROT = 0, 1, 2, 3, 4
MONITOR_SETTLE, MONITOR_ERROR_TRANS, MONITOR_ERROR_ROT = 5, 6, 7
MONITOR_SIZE = 8
# out indices
OUT_WRENCH, OUT_DESIRED, OUT_C, OUT_C_TRANS, OUT_C_ROT, OUT_G_TRANS, OUT_G_ROT = 0, 6, 12, 13, 14, 15, 16
OUT_SIZE = 17
# status
OK, NOT_FINITE = 0, 1


def impedance_params(config) -> np.ndarray:
    """The kernel's ``impedance`` (8,) from an :class:`~nudgebot.control.impedance.ImpedanceConfig`."""
    return np.array([config.damping_trans_low, config.damping_trans_high, config.damping_rot_low,
                     config.damping_rot_high, config.rest_damping_trans, config.rest_damping_rot,
                     config.max_force_n, config.max_torque_nm], dtype=float)


@njit(cache=True, error_model="numpy", inline="always")
def _segment_error(vx, vy, vz, dx, dy, dz):
    speed_sq = dx * dx + dy * dy + dz * dz
    if speed_sq == 0.0:
        along = 0.0
    else:
        along = (vx * dx + vy * dy + vz * dz) / speed_sq
        along = 0.0 if 0.0 > along else along
        along = 1.0 if 1.0 < along else along
    ex, ey, ez = vx - along * dx, vy - along * dy, vz - along * dz
    return math.sqrt(ex * ex + ey * ey + ez * ez)


@njit(cache=True, error_model="numpy", inline="always")
def _rate_limited(previous, mean, tolerance, error_ref, ascent):
    x = (mean - tolerance) / error_ref
    x = 0.0 if 0.0 > x else x
    target, rising = 1.0 - (1.0 if 1.0 < x else x), previous + ascent
    return rising if rising < target else target


@njit(cache=True, error_model="numpy")
def confidence_step(twist, desired, held, limits, monitor, errors):
    """Push one sample into the monitor (``monitor``, ``errors`` updated in place) and return
    (status, c_p, c_o). twist, desired (6,) [m/s, rad/s] world."""
    vx, vy, vz, wx, wy, wz = twist[0], twist[1], twist[2], twist[3], twist[4], twist[5]
    dvx, dvy, dvz, dwx, dwy, dwz = desired[0], desired[1], desired[2], desired[3], desired[4], desired[5]
    if held:  # someone touches the arm: slower than asked is disagreement too
        ex, ey, ez = vx - dvx, vy - dvy, vz - dvz
        trans_error = math.sqrt(ex * ex + ey * ey + ez * ez)
        ex, ey, ez = wx - dwx, wy - dwy, wz - dwz
        rot_error = math.sqrt(ex * ex + ey * ey + ez * ez)
    else:
        trans_error = _segment_error(vx, vy, vz, dvx, dvy, dvz)
        rot_error = _segment_error(wx, wy, wz, dwx, dwy, dwz)
    if not (math.isfinite(trans_error) and math.isfinite(rot_error)):
        return NOT_FINITE, 1.0, 1.0
    settle = monitor[MONITOR_SETTLE]
    if settle != 0.0:  # after a settling reset: confident, the window untouched
        settle = 0.0 if (held or (trans_error <= limits[0] and rot_error <= limits[3])) else settle - 1.0
        monitor[MONITOR_SETTLE] = settle
        if settle != 0.0:
            monitor[MONITOR_ERROR_TRANS], monitor[MONITOR_ERROR_ROT] = trans_error, rot_error
            return OK, 1.0, 1.0
    size = errors.shape[1]
    head = int(monitor[MONITOR_HEAD])
    trans_sum = monitor[MONITOR_TRANS_SUM] + (trans_error - errors[0, head])
    rot_sum = monitor[MONITOR_ROT_SUM] + (rot_error - errors[1, head])
    monitor[MONITOR_TRANS_SUM], monitor[MONITOR_ROT_SUM] = trans_sum, rot_sum
    errors[0, head], errors[1, head] = trans_error, rot_error
    monitor[MONITOR_HEAD] = head + 1 if head + 1 < size else 0
    c_trans = _rate_limited(monitor[MONITOR_C_TRANS], trans_sum / size, limits[0], limits[1], limits[2])
    c_rot = _rate_limited(monitor[MONITOR_C_ROT], rot_sum / size, limits[3], limits[4], limits[5])
    monitor[MONITOR_C_TRANS], monitor[MONITOR_C_ROT] = c_trans, c_rot
    monitor[MONITOR_ERROR_TRANS], monitor[MONITOR_ERROR_ROT] = trans_error, rot_error
    return OK, c_trans, c_rot


@njit(cache=True, error_model="numpy")
def control_step(position, quat, twist, ds, ramp, ramp_rate_per_s, held, gain_scale, inertia, feedforward,
                 impedance, limits, monitor, errors, out):
    """One control period into ``out`` (module doc); returns OK or NOT_FINITE (a non-finite twist).

    position (3,) m, quat (4,) unit wxyz, twist (6,) [m/s, rad/s], world; ramp: the soft start's
    factor s in [0, 1], ramp_rate_per_s its rate ṡ; held: someone touches the arm; gain_scale
    multiplies D; inertia: Λ (6, 6) world, used when ``feedforward``.
    """
    # the DS's velocity A d(x, x*): position error, then the rotation vector of q ⊗ q*⁻¹ (short way)
    ox, oy, oz = rotation_vector(quat[0], quat[1], quat[2], quat[3], ds[3], ds[4], ds[5], ds[6])
    unramped = np.empty(6)
    unramped[0] = ds[7] * (position[0] - ds[0])
    unramped[1] = ds[8] * (position[1] - ds[1])
    unramped[2] = ds[9] * (position[2] - ds[2])
    unramped[3] = ds[10] * ox
    unramped[4] = ds[11] * oy
    unramped[5] = ds[12] * oz
    desired = out[OUT_DESIRED:OUT_DESIRED + 6]
    for i in range(6):
        desired[i] = unramped[i] * ramp if ramp < 1.0 else unramped[i]
    status, c_trans, c_rot = confidence_step(twist, desired, held, limits, monitor, errors)
    if status != OK:
        return status
    # the impedance law, its feed-forward c Λ ẍ_d with ẍ_d = s A ẋ + ṡ A d added before saturation
    d_trans = impedance[0] + c_trans * (impedance[1] - impedance[0])
    d_rot = impedance[2] + c_rot * (impedance[3] - impedance[2])
    g_trans, g_rot = gain_scale * c_trans * d_trans, gain_scale * c_rot * d_rot
    r_trans, r_rot = (1.0 - c_trans) * impedance[4], (1.0 - c_rot) * impedance[5]
    wrench = np.empty(6)
    for i in range(3):
        wrench[i] = g_trans * (desired[i] - twist[i]) - r_trans * twist[i]
        wrench[i + 3] = g_rot * (desired[i + 3] - twist[i + 3]) - r_rot * twist[i + 3]
    if feedforward:
        rate = ramp_rate_per_s if ramp < 1.0 else 0.0
        accel = np.empty(6)
        for i in range(6):
            accel[i] = ramp * ds[7 + i] * twist[i] + rate * unramped[i]
        for i in range(6):
            f = 0.0
            for j in range(6):
                f += inertia[i, j] * accel[j]
            wrench[i] += (gain_scale * c_trans if i < 3 else gain_scale * c_rot) * f
    fx, fy, fz = bounded3(wrench[0], wrench[1], wrench[2], impedance[6])
    mx, my, mz = bounded3(wrench[3], wrench[4], wrench[5], impedance[7])
    out[0], out[1], out[2], out[3], out[4], out[5] = fx, fy, fz, mx, my, mz
    out[OUT_C] = c_rot if c_rot < c_trans else c_trans
    out[OUT_C_TRANS], out[OUT_C_ROT] = c_trans, c_rot
    out[OUT_G_TRANS], out[OUT_G_ROT] = g_trans, g_rot
    return OK


@njit(cache=True, error_model="numpy")
def task_inertia_into(jacobian, minv_jt, regularisation, out):
    """Λ = (J M⁻¹ Jᵀ + ε I)⁻¹ (6, 6) into ``out`` (the reference: ``feedforward.regularised_inertia``), by
    Cholesky. jacobian (6, n) world [lin; ang]; minv_jt (6, n) the rows (M⁻¹ Jᵀ)ᵀ; ε: ``regularisation``.
    Returns OK, or NOT_FINITE for a non-finite or not positive definite J M⁻¹ Jᵀ + ε I."""
    n = jacobian.shape[1]
    a = np.empty((6, 6))
    for i in range(6):
        for j in range(i, 6):
            acc = 0.0
            for k in range(n):
                acc += jacobian[i, k] * minv_jt[j, k]
            a[i, j] = acc
    for i in range(6):  # symmetric by construction: the upper triangle, mirrored, and ε on the diagonal
        a[i, i] += regularisation
        for j in range(i):
            a[i, j] = a[j, i]
    lower = np.zeros((6, 6))
    for j in range(6):
        d = a[j, j]
        for k in range(j):
            d -= lower[j, k] * lower[j, k]
        if not d > 0.0:  # NaN fails too
            return NOT_FINITE
        lower[j, j] = math.sqrt(d)
        for i in range(j + 1, 6):
            s = a[i, j]
            for k in range(j):
                s -= lower[i, k] * lower[j, k]
            lower[i, j] = s / lower[j, j]
    inv_lower = np.zeros((6, 6))  # L⁻¹, lower triangular
    for i in range(6):
        inv_lower[i, i] = 1.0 / lower[i, i]
        for j in range(i):
            s = 0.0
            for k in range(j, i):
                s -= lower[i, k] * inv_lower[k, j]
            inv_lower[i, j] = s / lower[i, i]
    for i in range(6):  # Λ = L⁻ᵀ L⁻¹
        for j in range(i, 6):
            acc = 0.0
            for k in range(j, 6):
                acc += inv_lower[k, i] * inv_lower[k, j]
            out[i, j] = out[j, i] = acc
    return OK
