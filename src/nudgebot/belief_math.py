"""Pure mathematics of the belief filter's hot path (see :mod:`nudgebot.belief`).

Two pieces, each written for few numpy calls, because at the filter's particle
counts numpy's per-call overhead, not arithmetic, sets the update rate:

* :func:`noise_bank` / :func:`noise_window` — process noise read as one contiguous
  window, at a random offset, of a bank of standard normals drawn once;
* :func:`twist_log_likelihood` — the Gaussian twist likelihood in closed form
  from a few linear functionals of each particle.

Particle states are columns of a (9, N) array: attractor position p* (3) m,
attractor quaternion q* (4) wxyz, A_p, A_o (1/s); world frame.
"""

from __future__ import annotations

import numpy as np

from nudgebot.errors import NudgebotError

POS, QUAT, A_P, A_O = slice(0, 3), slice(3, 7), 7, 8
NOISE_BANK_MIN_DRAWS = 1 << 18  # 2 MiB of float64: stays in a core's L2 cache
NOISE_BANK_WINDOWS = 8  # the bank holds at least this many windows
# sums of rows, cheaper than einsum here: (2, 7) [p*², u², −2 p·p*] -> [‖p*‖² − 2 p·p*, |u|²],
# (1, 4) [p*², −2 p·p*] -> ‖p*‖² − 2 p·p*
_SUM_THREES = np.array([[1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.0]])
_SUM_FOUR = np.ones((1, 4))
# the likelihood's (12, 9) product (see twist_log_likelihood): constant p* rows, and the flat
# slots the pose and twist fill, in the order they are listed there
_PRODUCT = np.zeros((12, 9))
_PRODUCT[[0, 1, 2], [0, 1, 2]] = 1.0
_PRODUCT_SLOTS = np.ravel_multi_index(np.array(
    [(row, col) for row in (3, 4, 5) for col in (3, 4, 5, 6)] + [(6, col) for col in (0, 1, 2)]
    + [(7, col) for col in (3, 4, 5, 6)] + [(8, 7), (9, 8)] + [(10, col) for col in (0, 1, 2)]
    + [(11, col) for col in (3, 4, 5, 6)]).T, (12, 9))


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
    """(N,) ``log wᵢ = −‖v − vᵢ‖²/σ_v² − ‖ω − ωᵢ‖²/σ_ω²`` for the particles ``state`` (9, N).

    ``vᵢ = s A_p,i (p − p*ᵢ)`` and ``ωᵢ = s A_o,i rotvec(q ⊗ q*ᵢ⁻¹)`` (short way round) are the
    particles' predicted twists at the pose ``position`` (3,) m, ``orientation`` (4,) unit
    wxyz (None: position only, ``twist`` (3,) and no rotation term), scaled by ``scale`` s.

    Closed form, without forming the predicted twists: rel = q ⊗ q*⁻¹ = (w, u) is linear
    in q*, so one (K, 9) @ (9, N) product gives p*, u, w, the gains g = s A/σ and the
    linear terms v·p*, p·p*, ω·u. Then ``‖v − g e‖²/σ² = ‖v‖²/σ² + g (g‖e‖² − 2 v·e/σ)``
    with ‖e‖² = ‖p‖² − 2 p·p* + ‖p*‖² (float64: the cancellation costs < 1e-12 in log w
    at table gains), and, rotvec being u·θ/|u|·sign(w) with θ = 2 atan2(|u|, |w|),
    ``‖ω − h rotvec‖²/σ_ω² = ‖ω‖²/σ_ω² + h' (h' (θ/2)² − 2 (θ/2)/|u| sign(w) ω·u/σ_ω)``,
    h' = 2h/σ_ω. |u| comes from u itself, not from 1 − w² (small-angle precision);
    θ/|u| → 2/|w| as |u| → 0, and |u| = 0 gives a zero rotation vector exactly.
    """
    px, py, pz = position.tolist()
    vx, vy, vz, *omega = twist.tolist()
    const = (vx * vx + vy * vy + vz * vz) / sigma_v**2
    c = 2.0 / sigma_v
    offset = -c * (vx * px + vy * py + vz * pz)  # −2 v·e/σ_v = offset + 2 v·p*/σ_v
    position_sq = px * px + py * py + pz * pz
    g = scale / sigma_v
    if orientation is None:
        product = np.array([  # (6, 9): rows p* (3), −2 p·p*, g_p, 2 v·p*/σ_v
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [-2.0 * px, -2.0 * py, -2.0 * pz, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, g, 0.0],
            [c * vx, c * vy, c * vz, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        ])
        work = product @ state
        np.square(work[:3], out=work[:3])
        squares = _SUM_FOUR.dot(work[:4])  # (1, N) ‖p*‖² − 2 p·p*
        gain, linear = work[4:5], work[5:6]
    else:
        qw, qx, qy, qz = orientation.tolist()
        ox, oy, oz = omega
        const += (ox * ox + oy * oy + oz * oz) / sigma_w**2
        d = -2.0 / sigma_w
        h = 2.0 * scale / sigma_w
        product = _PRODUCT.copy()  # (12, 9) on [p*, q* = (w*, x*, y*, z*), A_p, A_o]; p* rows set
        product.flat[_PRODUCT_SLOTS] = [  # one conversion from a flat list: nested lists cost 4x more
            qx, -qw, qz, -qy, qy, -qz, -qw, qx, qz, qy, -qx, -qw,  # u = vector part of q ⊗ q*⁻¹
            -2.0 * px, -2.0 * py, -2.0 * pz,  # −2 p·p*
            qw, qx, qy, qz,  # w
            g, h,  # g_p, h'
            c * vx, c * vy, c * vz,  # 2 v·p*/σ_v
            d * (ox * qx + oy * qy + oz * qz), d * (oz * qy - ox * qw - oy * qz),  # −2 ω·u/σ_ω
            d * (ox * qz - oy * qw - oz * qx), d * (oy * qx - ox * qy - oz * qw)]
        work = product @ state
        np.square(work[:6], out=work[:6])
        squares = _SUM_THREES.dot(work[:7])  # (2, N) ‖p*‖² − 2 p·p*, |u|²
        norm = np.sqrt(squares[1])
        w = work[7]
        half = np.arctan2(norm, np.abs(w))  # θ/2 in [0, π/2]
        np.square(half, out=squares[1])
        np.maximum(norm, 1e-300, out=norm)
        ratio = np.divide(half, norm, out=norm)
        np.copysign(ratio, w, out=ratio)  # (θ/2)/|u| · sign(w)
        gain, linear = work[8:10], work[10:12]  # (2, N) each
        np.multiply(ratio, linear[1], out=linear[1])
    squares[0] += position_sq  # ‖e‖²
    linear[0] += offset  # −2 v·e/σ_v
    # per row: g (g·square + linear), g = s A/σ — the quadratic and cross terms of ‖·‖²/σ²
    np.multiply(gain, squares, out=squares)
    squares += linear
    squares *= gain
    log_w = np.subtract(-const, squares[0], out=linear[0])
    if orientation is not None:
        log_w -= squares[1]
    return log_w
