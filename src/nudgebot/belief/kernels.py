"""Pure mathematics of the belief filter's hot path (see :mod:`nudgebot.belief.filter`).

Two pieces, each written for few numpy calls, because at the filter's particle
counts numpy's per-call overhead, not arithmetic, sets the update rate:

* :func:`noise_bank` / :func:`noise_window` — process noise read as one contiguous
  window, at a random offset, of a bank of standard normals drawn once;
* :func:`twist_log_likelihood` — the Gaussian twist likelihood in closed form
  from a few linear functionals of each particle.

Particle states are columns of a (10, N) array: attractor position p* (3) m,
attractor quaternion q* (4) wxyz, A_p, A_o (1/s), and a constant 1; world frame.
"""

from __future__ import annotations

import numpy as np

from nudgebot.errors import NudgebotError

POS, QUAT, A_P, A_O, ONE = slice(0, 3), slice(3, 7), 7, 8, 9
STATE_ROWS = 10  # the nine parameters, then a row of ones: constants ride in the likelihood's product
NOISE_BANK_MIN_DRAWS = 1 << 18  # 2 MiB of float64: stays in a core's L2 cache
NOISE_BANK_WINDOWS = 8  # the bank holds at least this many windows
# |u| gets a floor of 1e-150 from a constant row squared into |u|², so (θ/2)/|u| needs no guard call:
# at u = 0 exactly it is the limit 1/|w|, elsewhere |u| changes by < 1e-300/|u|
_TINY_ROOT = 1e-150
# w gets an offset of 1e-300 from the ones row, so |u|/w is finite at w = 0 exactly (a half turn,
# where atan gives π/2 as it should); any |w| that matters is unchanged
_TINY_W = 1e-300


def _product_template(rows: int, constant: list[tuple[int, int, float]], slots: list[tuple[int, int]]):
    """A (rows, 10) product with its constant entries set, and the flat indices of its other ``slots``."""
    product = np.zeros((rows, STATE_ROWS))
    for row, col, value in constant:
        product[row, col] = value
    return product, np.ravel_multi_index(np.array(slots).T, product.shape)


# The likelihood's product on [p*, q* = (w*, x*, y*, z*), A_p, A_o, 1], rows (see twist_log_likelihood):
# e = p* − p (3), u (3), the floor, −const, w, the linear terms over κ (2). The rows the sums read
# come first; the slots are filled in the order they are listed here.
_PRODUCT, _PRODUCT_SLOTS = _product_template(
    11, [(0, 0, 1.0), (1, 1, 1.0), (2, 2, 1.0), (6, ONE, _TINY_ROOT), (8, ONE, _TINY_W)],
    [(row, ONE) for row in (0, 1, 2)] + [(row, col) for row in (3, 4, 5) for col in (3, 4, 5, 6)]
    + [(7, ONE)] + [(8, col) for col in (3, 4, 5, 6)] + [(9, col) for col in (0, 1, 2, ONE)]
    + [(10, col) for col in (3, 4, 5, 6)])
# sums of the first 8 rows, squared but for −const: ‖e‖², |u|² + floor², −const
_SUMS = np.zeros((3, 8))
_SUMS[0, 0:3] = _SUMS[1, 3:7] = _SUMS[2, 7] = 1.0
# position only: e (3), −const, the linear term over κ
_PRODUCT_3, _PRODUCT_3_SLOTS = _product_template(
    5, [(0, 0, 1.0), (1, 1, 1.0), (2, 2, 1.0)],
    [(row, ONE) for row in (0, 1, 2)] + [(3, ONE)] + [(4, col) for col in (0, 1, 2, ONE)])
_SUMS_3 = np.zeros((2, 4))
_SUMS_3[0, 0:3] = _SUMS_3[1, 3] = 1.0


def noise_bank(rng: np.random.Generator, window: int) -> np.ndarray:
    """(L,) float64 standard normals, read-only, for windows of ``window`` draws.

    L = max(2¹⁸, 8·window). The filter reads each update's process noise as one
    contiguous window of the bank (:func:`noise_window`): sequential reads from
    cache instead of generating 9·N normals per update, the cost that dominated
    the update. Within a window the draws are independent normals. Windows of
    successive updates start at independent uniform offsets, so a particle meets
    a value it has met before only when two offsets coincide to within its
    index drift (probability ~1e-5 per update); summed over updates the walk is
    Gaussian, which is all process noise has to be — a jitter that keeps the
    cloud diverse, whose scale is itself a tuning value.
    """
    if not isinstance(window, int) or window < 1:
        raise NudgebotError(f"noise_bank: expected a window of at least 1 draw, got {window!r}")
    bank = rng.standard_normal(max(NOISE_BANK_MIN_DRAWS, NOISE_BANK_WINDOWS * window))
    bank.setflags(write=False)
    return bank


def noise_window(bank: np.ndarray, fraction: float, size: int) -> np.ndarray:
    """(size,) contiguous read-only view of ``bank`` (L,) from offset ⌊fraction·(L − size + 1)⌋.

    ``fraction`` is a uniform draw in [0, 1) (the caller's generator), so every
    offset with a full window is equally likely.
    """
    if not 0.0 <= fraction < 1.0 or not 1 <= size <= bank.shape[0]:
        raise NudgebotError(f"noise_window: expected fraction in [0, 1) and 1 <= size <= {bank.shape[0]}, "
                            f"got {fraction!r}, {size!r}")
    start = int(fraction * (bank.shape[0] - size + 1))
    return bank[start:start + size]


def twist_log_likelihood(state: np.ndarray, position: np.ndarray, orientation: np.ndarray | None,
                         twist: np.ndarray, scale: float, sigma_v: float, sigma_w: float) -> np.ndarray:
    """(N,) ``log wᵢ = −‖v − vᵢ‖²/σ_v² − ‖ω − ωᵢ‖²/σ_ω²`` for the particles ``state`` (10, N).

    ``state`` rows: p* (3) m, q* (4) wxyz, A_p, A_o, then ones. ``vᵢ = s A_p,i (p − p*ᵢ)`` and
    ``ωᵢ = s A_o,i rotvec(q ⊗ q*ᵢ⁻¹)`` (short way round) are the particles' predicted twists at
    the pose ``position`` (3,) m, ``orientation`` (4,) unit wxyz (None: position only,
    ``twist`` (3,) and no rotation term), scaled by ``scale`` s.

    Closed form, without forming the predicted twists: e = p* − p and rel = q ⊗ q*⁻¹ = (w, u)
    are affine in the state, so one (11, 10) @ (10, N) product gives e, u, w, the linear
    terms and the constant (through the ones row). With g = κ A, κ = s/σ_v,
    ``‖v − g e‖²/σ² = ‖v‖²/σ² + κ² A (A‖e‖² − 2 v·e/(σκ))``, and, rotvec being
    u·θ/|u|·sign(w) with θ = 2 atan2(|u|, |w|), ``‖ω − A_o s rotvec‖²/σ_ω² = ‖ω‖²/σ_ω² +
    κ'² A_o (A_o (θ/2)² − 2 (θ/2)/|u| sign(w) ω·u/(σ_ω κ'))``, κ' = 2s/σ_ω: the gains are the
    state's own rows, and κ rides on the product's coefficients and the final sum. |u| comes
    from u itself, not from 1 − w² (small-angle precision), and sign(w)·θ/2 = atan(|u|/w) in
    one call (atan is odd); θ/|u| → 2/|w| as |u| → 0, and |u| = 0 gives a zero rotation
    vector exactly.
    """
    px, py, pz = position.tolist()
    vx, vy, vz, *omega = twist.tolist()
    const = (vx * vx + vy * vy + vz * vz) / sigma_v**2
    if orientation is not None:
        ox, oy, oz = omega
        const += (ox * ox + oy * oy + oz * oz) / sigma_w**2
    if scale == 0.0:  # every particle predicts a zero twist
        return np.full(state.shape[1], -const)
    # −2 v·e/(σ_v κ) = −2 v·e/s on [p*, 1]
    linear_v = [2.0 * vx / scale, 2.0 * vy / scale, 2.0 * vz / scale, -2.0 * (vx * px + vy * py + vz * pz) / scale]
    kappa_sq = (scale / sigma_v) ** 2
    gains = state[A_P:A_O + 1]  # (2, N) A_p, A_o
    if orientation is None:
        product = _PRODUCT_3.copy()
        product.reshape(-1)[_PRODUCT_3_SLOTS] = [-px, -py, -pz, -const, *linear_v]
        work = product.dot(state)  # (5, N)
        np.square(work[:3], out=work[:3])
        sums = _SUMS_3.dot(work[:4])  # (2, N) ‖e‖², −const
        gain, linear, terms, combine = gains[:1], work[4:5], sums[:1], np.array([-kappa_sq, 1.0])
    else:
        qw, qx, qy, qz = orientation.tolist()
        d = -1.0 / scale  # −2 ω·u/(σ_ω κ')
        product = _PRODUCT.copy()  # (11, 10); one conversion from a flat list: nested lists cost 4x more
        product.reshape(-1)[_PRODUCT_SLOTS] = [
            -px, -py, -pz,  # e = p* − p
            qx, -qw, qz, -qy, qy, -qz, -qw, qx, qz, qy, -qx, -qw,  # u = vector part of q ⊗ q*⁻¹
            -const,
            qw, qx, qy, qz,  # w
            *linear_v,
            d * (ox * qx + oy * qy + oz * qz), d * (oz * qy - ox * qw - oy * qz),
            d * (ox * qz - oy * qw - oz * qx), d * (oy * qx - ox * qy - oz * qw)]
        work = product.dot(state)  # (11, N)
        np.square(work[:7], out=work[:7])
        sums = _SUMS.dot(work[:8])  # (3, N) ‖e‖², |u|² (floored), −const
        norm = np.sqrt(sums[1])
        # atan is odd: atan(|u|/w) = sign(w)·atan2(|u|, |w|) = sign(w)·θ/2, θ/2 in [0, π/2] the short way
        signed_half = np.arctan(np.divide(norm, work[8], out=work[8]), out=work[8])
        np.square(signed_half, out=sums[1])
        ratio = np.divide(signed_half, norm, out=norm)  # (θ/2)/|u| · sign(w)
        gain, linear, terms = gains, work[9:11], sums[:2]  # (2, N) each
        np.multiply(ratio, linear[1], out=linear[1])
        combine = np.array([-kappa_sq, -(2.0 * scale / sigma_w) ** 2, 1.0])
    # per row: A (A·square + linear/κ), times −κ² in the sum — the quadratic and cross terms of ‖·‖²/σ²
    np.multiply(gain, terms, out=terms)
    terms += linear
    terms *= gain
    return combine.dot(sums)


def posterior_mass(state: np.ndarray, weights: np.ndarray, total: float, columns: np.ndarray,
                   rotation_scale: float | None) -> np.ndarray:
    """(K,) the weight of the particles nearest each candidate, normalised: state (10, N) the particles
    as weighed, weights (N,) summing to ``total``, columns (10, K) — or (10, 2K) with ``rotation_scale``
    k of :func:`nudgebot.ds.pose_distance_sq`'s rotation term — the candidates as the filter stores
    them for this product (the argmin of pose_distance_sq: terms constant per particle drop out)."""
    product = state.T.dot(columns)  # (N, K) or (N, 2K)
    if rotation_scale is not None:
        k = columns.shape[1] // 2
        score = product[:, :k]
        score -= rotation_scale * np.abs(product[:, k:])
    else:
        k, score = columns.shape[1], product
    return np.bincount(score.argmin(axis=1), weights=weights, minlength=k) / total
