"""The belief update's per-particle work compiled (numba, cached on disk once per install).

:class:`nudgebot.belief.filter.BeliefFilter` calls three kernels per update, each one pass over the
particles ``state`` (10, N) (rows as :mod:`nudgebot.belief.kernels` lays them out):

- :func:`predict_weigh`: the process noise (a window of the bank, scaled per row), the quaternions
  renormalised and the gains clipped, then each particle's log-likelihood and weight;
- :func:`weighted_moments`: the weighted sums of the rows and the weighted quaternion scatter;
- :func:`resample_into`: systematic resampling of the survivors and the candidates' replenishment.

The random draws stay the caller's (its generator); the numpy forms in :mod:`nudgebot.belief.kernels`
and the filter's own arithmetic are the reference these are tested against.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from nudgebot.belief.kernels import A_O, A_P, ONE

SMALL_ANGLE_RAD = 1e-7  # as nudgebot.geometry: below it the rotation vector's first-order form


@njit(cache=True, error_model="numpy")
def predict_weigh(state, window, scales, gain_low, gain_high, rotation, position, orientation, twist, scale,
                  sigma_v, sigma_w, log_w, raw, sums, scatter):
    """Predict and weigh in place. state (10, N); window (R·N,) standard normals with R = 9 (``rotation``)
    or 4 (p*, A_p); scales (R,) their stds; gain_low, gain_high (2,) the A_p, A_o bounds; position (3,) m,
    orientation (4,) unit wxyz, twist (6,) or (3,) [m/s, rad/s] world; scale s: the soft start on ẋ_d;
    sigma_v m/s, sigma_w rad/s. Out: log_w (N,) = −‖v − vᵢ‖²/σ_v² − ‖ω − ωᵢ‖²/σ_ω², raw (N,) = exp(log_w),
    and with these weights sums (10,) and scatter (4, 4) as :func:`weighted_moments` gives them."""
    n = state.shape[1]
    px, py, pz = position[0], position[1], position[2]
    vx, vy, vz = twist[0], twist[1], twist[2]
    inv_v, inv_w = 1.0 / (sigma_v * sigma_v), 1.0 / (sigma_w * sigma_w)
    if rotation:
        ox, oy, oz = twist[3], twist[4], twist[5]
        qw, qx, qy, qz = orientation[0], orientation[1], orientation[2], orientation[3]
    else:
        ox = oy = oz = qw = qx = qy = qz = 0.0
    # row by row first: contiguous passes the compiler vectorises
    for k in range(9 if rotation else 4):  # noise rows: p* (3), q* (4), A_p, A_o; position only p* (3), A_p
        row = k if (rotation or k < 3) else A_P
        std, offset = scales[k], k * n
        for i in range(n):
            state[row, i] += std * window[offset + i]
    if rotation:
        for i in range(n):
            norm = math.sqrt(state[3, i] * state[3, i] + state[4, i] * state[4, i] + state[5, i] * state[5, i]
                             + state[6, i] * state[6, i])
            state[3, i] /= norm
            state[4, i] /= norm
            state[5, i] /= norm
            state[6, i] /= norm
    for i in range(n):
        state[A_P, i] = min(max(state[A_P, i], gain_low[0]), gain_high[0])
        state[A_O, i] = min(max(state[A_O, i], gain_low[1]), gain_high[1])
    # the translation term and the rotation's vector part u and w, without calls: the compiler vectorises it;
    # then the calls (atan2, exp) one particle at a time. raw holds |u| meanwhile, log_w the partial sum
    for i in range(n):
        g = scale * state[A_P, i]
        ex, ey, ez = vx - g * (px - state[0, i]), vy - g * (py - state[1, i]), vz - g * (pz - state[2, i])
        log_w[i] = -(ex * ex + ey * ey + ez * ez) * inv_v
    if rotation:
        for i in range(n):
            # rel = q ⊗ q*⁻¹, the short way round: w ≥ 0 (the sign of (w, u) flipped with it)
            sw, sx, sy, sz = state[3, i], state[4, i], state[5, i], state[6, i]
            rw = qw * sw + qx * sx + qy * sy + qz * sz
            flip = -1.0 if rw < 0.0 else 1.0
            ux = flip * ((sw * qx - qw * sx) - (qy * sz - qz * sy))
            uy = flip * ((sw * qy - qw * sy) - (qz * sx - qx * sz))
            uz = flip * ((sw * qz - qw * sz) - (qx * sy - qy * sx))
            un = math.sqrt(ux * ux + uy * uy + uz * uz)
            rw = flip * rw
            k = scale * state[A_O, i] * (2.0 * math.atan2(un, rw) / un if un > SMALL_ANGLE_RAD else 2.0 / rw)
            wx, wy, wz = ox - k * ux, oy - k * uy, oz - k * uz
            log_w[i] -= (wx * wx + wy * wy + wz * wz) * inv_w
    for i in range(n):
        raw[i] = math.exp(log_w[i])
    weighted_moments(state, raw, rotation, sums, scatter)


@njit(cache=True, error_model="numpy")
def weighted_moments(state, raw, rotation, sums, scatter):
    """sums (10,) = Σ wᵢ xᵢ over the rows (the ones row: the total); scatter (4, 4) = Σ wᵢ qᵢ qᵢᵀ (zeros
    unless ``rotation``). state (10, N), raw (N,) the weights."""
    sums[:] = 0.0
    scatter[:] = 0.0
    n = state.shape[1]
    for i in range(n):
        w = raw[i]
        for r in range(ONE + 1):
            sums[r] += w * state[r, i]
        if rotation:
            for a in range(4):
                wa = w * state[3 + a, i]
                for b in range(a, 4):
                    scatter[a, b] += wa * state[3 + b, i]
    if rotation:
        for a in range(4):
            for b in range(a):
                scatter[a, b] = scatter[b, a]


@njit(cache=True, error_model="numpy")
def resample_into(state, raw, total, kept, u_pointers, cycle, start, out):
    """Systematic resampling: ``kept`` survivors of ``state`` (10, N) by the weights raw (N,) summing to
    ``total`` with the offset ``u_pointers`` in [0, 1), then N − kept columns of ``cycle`` (10, N + K)
    from ``start``, into ``out`` (10, N); particle i keeps ⌊kept·Cᵢ + 1 − u⌋ − ⌊kept·Cᵢ₋₁ + 1 − u⌋ copies."""
    n = state.shape[1]
    rows = state.shape[0]
    factor = kept / total
    running = 0.0
    previous = 0
    column = 0
    for i in range(n):
        increment = raw[i] * factor
        running = (increment + (1.0 - u_pointers)) if i == 0 else running + increment
        reached = kept if i == n - 1 else int(running)
        reached = kept if reached > kept else reached  # rounding put an early Cᵢ above 1
        for _ in range(reached - previous):
            for r in range(rows):
                out[r, column] = state[r, i]
            column += 1
        if reached > previous:
            previous = reached
    for j in range(n - column):
        for r in range(rows):
            out[r, column + j] = cycle[r, start + j]


@njit(cache=True, error_model="numpy")
def update_pass(state, window, scales, gain_low, gain_high, rotation, position, orientation, twist, scale,
                sigma_v, sigma_w, kept, u_pointers, cycle, start, log_w, raw, sums, scatter, out):
    """One whole update: :func:`predict_weigh` (the weights renormalised in log space when every particle
    is far: a total at or below 1e-100), then :func:`resample_into` ``out``. Returns the effective sample
    size total² / Σ wᵢ² of the weights."""
    predict_weigh(state, window, scales, gain_low, gain_high, rotation, position, orientation, twist, scale,
                  sigma_v, sigma_w, log_w, raw, sums, scatter)
    if not sums[ONE] > 1e-100:
        top = log_w.max()
        for i in range(raw.shape[0]):  # the best particle has weight exp(0); all 1 if every one overflowed
            raw[i] = math.exp(log_w[i] - top) if math.isfinite(top) else 1.0
        weighted_moments(state, raw, rotation, sums, scatter)
    total = sums[ONE]
    squares = 0.0
    for i in range(raw.shape[0]):
        squares += raw[i] * raw[i]
    resample_into(state, raw, total, kept, u_pointers, cycle, start, out)
    return total * total / squares


@njit(cache=True, error_model="numpy")
def mean_action_into(sums, scatter, reference, rotation, squarings, a_rot_default, out):
    """The weighted-mean DS action into ``out`` (13,) laid out as ``DSAction.packed``: p* (3), q* (4), the
    gains (6). sums (10,), scatter (4, 4) as :func:`weighted_moments` gives them; with ``rotation`` q* is
    the scatter's dominant eigenvector by ``squarings`` squarings from ``reference`` (4,), w ≥ 0 (as
    ``nudgebot.geometry.principal_quat``); without it q* is ``reference`` and A_o ``a_rot_default``."""
    scale = 1.0 / sums[ONE]
    for r in range(3):
        out[r] = sums[r] * scale
    a_pos = sums[A_P] * scale
    if rotation:
        m = scatter * scale  # normalised: its powers would underflow for a tiny total
        power = m.copy()
        for _ in range(squarings):  # M^(2^k) by squaring (loops: numba's @ needs scipy's BLAS)
            square = np.zeros((4, 4))
            for a in range(4):
                for b in range(4):
                    for c in range(4):
                        square[a, b] += power[a, c] * power[c, b]
            power = square
        start, v = np.zeros(4), np.zeros(4)
        for a in range(4):
            for b in range(4):
                start[a] += m[a, b] * reference[b]
        for a in range(4):
            for b in range(4):
                v[a] += power[a, b] * start[b]
        norm = 1.0 / math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3])
        norm = norm if v[0] >= 0.0 else -norm
        for r in range(4):
            out[3 + r] = v[r] * norm
        a_rot = sums[A_O] * scale
    else:
        for r in range(4):
            out[3 + r] = reference[r]
        a_rot = a_rot_default
    for r in range(3):
        out[7 + r] = a_pos
        out[10 + r] = a_rot
