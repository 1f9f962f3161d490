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
    for i in range(n):
        a_p, a_o = state[A_P, i], state[A_O, i]
        g = scale * a_p
        ex, ey, ez = vx - g * (px - state[0, i]), vy - g * (py - state[1, i]), vz - g * (pz - state[2, i])
        value = -(ex * ex + ey * ey + ez * ez) * inv_v
        if rotation:
            # rel = q ⊗ q*⁻¹, the short way round
            sw, sx, sy, sz = state[3, i], state[4, i], state[5, i], state[6, i]
            rw = qw * sw + qx * sx + qy * sy + qz * sz
            if rw < 0.0:
                sw, sx, sy, sz, rw = -sw, -sx, -sy, -sz, -rw
            ux = (sw * qx - qw * sx) - (qy * sz - qz * sy)
            uy = (sw * qy - qw * sy) - (qz * sx - qx * sz)
            uz = (sw * qz - qw * sz) - (qx * sy - qy * sx)
            un = math.sqrt(ux * ux + uy * uy + uz * uz)
            k = scale * a_o * (2.0 * math.atan2(un, rw) / un if un > SMALL_ANGLE_RAD else 2.0 / rw)
            wx, wy, wz = ox - k * ux, oy - k * uy, oz - k * uz
            value -= (wx * wx + wy * wy + wz * wz) * inv_w
        log_w[i] = value
        raw[i] = math.exp(value)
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
