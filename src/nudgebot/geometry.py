"""Batched quaternion and pose mathematics.

Quaternions are ``wxyz`` and unit length; every function works on one value
(shape ``(4,)``) or a batch (shape ``(..., 4)``), broadcasting like numpy.
Rotation vectors are ``angle * axis`` in radians.

The pose error (docs/design.md "Foundations"): position ``p - p*``; orientation the
rotation vector of ``q ⊗ q*⁻¹`` (world frame), after flipping ``q*`` to the
hemisphere of ``q``. It is exactly zero at ``q = q*`` and finite everywhere.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from nudgebot.errors import NudgebotError

# Below this vector-part norm the rotation-vector map uses its Taylor series:
# 2·atan2(n, w)/n = (2/w)(1 − n²/(3w²) + …), exact to double precision here.
SMALL_ANGLE_RAD = 1e-7
_SMALL_ANGLE = SMALL_ANGLE_RAD
# A quaternion whose norm is further than this from 1 is not a rotation the
# caller meant; smaller deviations (rounding, float32 sensors) are normalised.
_UNIT_TOLERANCE = 1e-3
# average_quat's power iteration after its aligned start M r: M^8, by three squarings.
POWER_SQUARINGS = 3


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a ⊗ b``. ``a, b``: (..., 4) wxyz -> (..., 4) wxyz."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, dtype=float), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, dtype=float), -1, 0)
    return np.stack(
        (
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ),
        axis=-1,
    )


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    """Conjugate (= inverse for unit quaternions). (..., 4) wxyz -> (..., 4)."""
    q = np.asarray(q, dtype=float)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_multiply_conjugate(q: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``q ⊗ p⁻¹`` for unit quaternions, (..., 4) wxyz -> (..., 4).

    The vector part is written as ``w_p v_q − w_q v_p − v_q × v_p`` so that it is
    exactly zero, not rounding noise, when ``q = p``.
    """
    q = np.asarray(q, dtype=float)
    p = np.asarray(p, dtype=float)
    w, v = q[..., :1], q[..., 1:]
    wp, vp = p[..., :1], p[..., 1:]
    scalar = np.sum(q * p, axis=-1, keepdims=True)
    vector = (wp * v - w * vp) - np.cross(v, vp)
    return np.concatenate((scalar, vector), axis=-1)


def quat_to_rotvec(q: np.ndarray) -> np.ndarray:
    """Rotation vector of a unit quaternion, short way round.

    (..., 4) wxyz -> (..., 3) rad. ``q`` and ``-q`` give the same result;
    the identity gives exactly zero.
    """
    q = np.asarray(q, dtype=float)
    sign = np.where(q[..., :1] < 0.0, -1.0, 1.0)  # hemisphere w >= 0
    w = sign[..., 0] * q[..., 0]
    v = sign * q[..., 1:]
    n = np.linalg.norm(v, axis=-1)
    small = n < _SMALL_ANGLE
    safe_n = np.where(small, 1.0, n)
    safe_w = np.where(w > 0.5, w, 1.0)  # w ≈ 1 wherever the series is used
    scale = np.where(
        small,
        (2.0 / safe_w) * (1.0 - n**2 / (3.0 * safe_w**2)),
        2.0 * np.arctan2(n, w) / safe_n,
    )
    return v * scale[..., None]


def rotvec_to_quat(rotvec: np.ndarray) -> np.ndarray:
    """Unit quaternion of a rotation vector. (..., 3) rad -> (..., 4) wxyz."""
    rotvec = np.asarray(rotvec, dtype=float)
    angle = np.linalg.norm(rotvec, axis=-1)
    half = 0.5 * angle
    small = angle < _SMALL_ANGLE
    safe_angle = np.where(small, 1.0, angle)
    # sin(θ/2)/θ → 1/2 − θ²/48 as θ → 0
    sinc = np.where(small, 0.5 - angle**2 / 48.0, np.sin(half) / safe_angle)
    return np.concatenate((np.cos(half)[..., None], rotvec * sinc[..., None]), axis=-1)


def quat_from_axis_angle(axis: np.ndarray, angle_rad: float | np.ndarray) -> np.ndarray:
    """Unit quaternion rotating by ``angle_rad`` about ``axis`` (3,) -> (4,) wxyz."""
    axis = np.asarray(axis, dtype=float)
    norm = np.linalg.norm(axis, axis=-1, keepdims=True)
    if np.any(norm == 0.0):
        raise NudgebotError("quat_from_axis_angle: expected a non-zero rotation axis")
    return rotvec_to_quat(axis / norm * np.asarray(angle_rad, dtype=float)[..., None])


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion. (..., 4) wxyz -> (..., 3, 3)."""
    w, x, y, z = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    return np.stack(
        (
            np.stack((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)), -1),
            np.stack((2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)), -1),
            np.stack((2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)), -1),
        ),
        axis=-2,
    )


def quat_from_matrix(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion (4,) wxyz, w >= 0, of one rotation matrix (3, 3)."""
    m = np.asarray(rotation, dtype=float)
    # Shepperd's method: pivot on the largest of trace and diagonal for accuracy.
    trace = np.trace(m)
    candidates = np.array([trace, m[0, 0], m[1, 1], m[2, 2]])
    i = int(np.argmax(candidates))
    if i == 0:
        s = 2.0 * np.sqrt(1.0 + trace)
        q = np.array([0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s])
    elif i == 1:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = np.array([(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s])
    elif i == 2:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = np.array([(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s])
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = np.array([(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s])
    q /= np.linalg.norm(q)
    return q if q[0] >= 0.0 else -q


def normalize_quat(q: np.ndarray, what: str = "quaternion") -> np.ndarray:
    """Validate and normalise quaternions (..., 4) wxyz.

    Non-finite values, zero norm, or a norm further than 1e-3 from 1 are
    rejected with :class:`NudgebotError`; smaller deviations are normalised.
    """
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (4,):
        raise NudgebotError(f"{what}: expected shape (..., 4) wxyz, got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise NudgebotError(f"{what}: expected finite values, got {q.tolist()}")
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(np.abs(norm - 1.0) > _UNIT_TOLERANCE):
        raise NudgebotError(f"{what}: expected a unit quaternion (norm 1 ± 1e-3), got norm {norm.ravel().tolist()}")
    return q / norm


def orientation_error(q: np.ndarray, q_star: np.ndarray) -> np.ndarray:
    """Rotation vector of ``q ⊗ q*⁻¹``, world frame. (..., 4), (..., 4) -> (..., 3) rad.

    ``q*`` is flipped to the hemisphere of ``q`` first, so the error is the
    short way round and invariant to the sign of either quaternion.
    """
    q = np.asarray(q, dtype=float)
    q_star = np.asarray(q_star, dtype=float)
    dot = np.sum(q * q_star, axis=-1, keepdims=True)
    q_star = np.where(dot < 0.0, -q_star, q_star)
    return quat_to_rotvec(quat_multiply_conjugate(q, q_star))


def pose_error_norms(position: np.ndarray, orientation: np.ndarray, ee_position: np.ndarray,
                     ee_quat: np.ndarray) -> tuple[float, float]:
    """(m, rad): distance and shortest rotation angle from the pose ``ee_position`` (3,), ``ee_quat`` (4,)
    unit wxyz to ``position`` (3,), ``orientation`` (4,) unit wxyz, world. Scalar arithmetic: the session
    asks at the belief rate, where numpy's per-call overhead on small arrays would dominate."""
    (w, x, y, z), (ew, ex, ey, ez) = orientation.tolist(), ee_quat.tolist()
    dot = abs(w * ew + x * ex + y * ey + z * ez)
    return math.dist(position.tolist(), ee_position.tolist()), 2.0 * math.acos(dot if dot < 1.0 else 1.0)


def orientation_error_floats(q: Sequence[float], q_star: Sequence[float]) -> tuple[float, float, float]:
    """:func:`orientation_error` for one pair of unit quaternions, 4 floats each (wxyz), in scalar arithmetic.

    For the 1 kHz control path, where numpy's per-call overhead dominates; exactly zero
    at ``q = ±q*``. Returns the rotation vector (rad, world) as a tuple.
    """
    return rotation_vector_wxyz(*q, *q_star)


def rotation_vector_wxyz(w: float, x: float, y: float, z: float, sw: float, sx: float, sy: float,
                         sz: float) -> tuple[float, float, float]:
    """The rotation vector (rad, world) of q ⊗ q*⁻¹, the short way, from q = (w, x, y, z) and
    q* = (sw, sx, sy, sz), unit quaternions as 8 floats: :func:`orientation_error_floats`'s arithmetic,
    which the compiled kernels inline (scalars in, scalars out)."""
    rw = w * sw + x * sx + y * sy + z * sz
    if rw < 0.0:  # hemisphere of q
        sw, sx, sy, sz, rw = -sw, -sx, -sy, -sz, -rw
    # vector part of q ⊗ q*⁻¹ = w* v − w v* − v × v*
    rx = (sw * x - w * sx) - (y * sz - z * sy)
    ry = (sw * y - w * sy) - (z * sx - x * sz)
    rz = (sw * z - w * sz) - (x * sy - y * sx)
    n = math.sqrt(rx * rx + ry * ry + rz * rz)
    scale = 2.0 * math.atan2(n, rw) / n if n > SMALL_ANGLE_RAD else 2.0 / rw
    return scale * rx, scale * ry, scale * rz


def pose_error(
    position: np.ndarray, quat: np.ndarray, position_star: np.ndarray, quat_star: np.ndarray
) -> np.ndarray:
    """The pose error ``d(x, x*)`` (docs/design.md) = [p − p*, rotvec(q ⊗ q*⁻¹)].

    ``position``, ``position_star``: (..., 3) m world; ``quat``, ``quat_star``:
    (..., 4) wxyz world. Returns (..., 6): metres, then radians.
    """
    position = np.asarray(position, dtype=float)
    position_star = np.asarray(position_star, dtype=float)
    dp = position - position_star
    dr = orientation_error(quat, quat_star)
    dp, dr = np.broadcast_arrays(dp, dr)
    return np.concatenate((dp, dr), axis=-1)


def integrate_quat(q: np.ndarray, omega_world: np.ndarray, dt_s: float) -> np.ndarray:
    """Advance orientation (..., 4) wxyz by world angular velocity (..., 3) rad/s for dt_s."""
    return quat_multiply(rotvec_to_quat(np.asarray(omega_world, dtype=float) * dt_s), q)


def average_quat(quats: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Weighted average of unit quaternions (N, 4) wxyz with weights (N,) -> (4,).

    Markley's average: the dominant eigenvector of ``M = Σ wᵢ qᵢ qᵢᵀ``, sign-invariant
    and exact for identical inputs. It is found by power iteration on the 4 × 4 ``M``
    from ``M r`` for the heaviest input r, a sign-aligned weighted mean, already close
    to it for the concentrated clouds a filter produces; a few steps then cost far less
    than a general eigensolver on the hot path. Tests check it against ``numpy.linalg.eigh``.
    """
    return average_quat_columns(np.asarray(quats, dtype=float).T, np.asarray(weights, dtype=float))


def average_quat_columns(quats: np.ndarray, weights: np.ndarray, reference: np.ndarray | None = None) -> np.ndarray:
    """:func:`average_quat` for quaternions as columns (4, N) wxyz (a filter's layout).

    The power iteration starts from ``M r`` = Σ wᵢ (qᵢ·r) qᵢ, a sign-aligned mean, for a
    reference rotation ``r`` (4,) near the cloud: by default the heaviest input; a filter
    passes one it already has. Either gives the same eigenvector.
    """
    if reference is None:
        reference = quats[:, int(np.argmax(weights))]
    return principal_quat((quats * weights) @ quats.T, reference)


def principal_quat(scatter: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """The unit dominant eigenvector (4,) wxyz, w >= 0, of a quaternion scatter matrix
    ``M = Σ wᵢ qᵢ qᵢᵀ`` (4, 4) (weights summing to 1), by power iteration from ``M r`` for a
    reference rotation ``r`` (4,) near the cloud (see :func:`average_quat_columns`)."""
    power = scatter
    for _ in range(POWER_SQUARINGS):  # M^(2^k) by squaring; .dot: half of @'s overhead on 4 × 4
        power = power.dot(power)
    w, x, y, z = power.dot(scatter.dot(reference)).tolist()
    scale = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
    scale = scale if w >= 0.0 else -scale  # unit, w >= 0
    return np.array([w * scale, x * scale, y * scale, z * scale])


def quat_angle(q: np.ndarray, q_star: np.ndarray) -> np.ndarray:
    """Angle (rad) of the shortest rotation between orientations. (..., 4) -> (...)."""
    dot = np.abs(np.sum(np.asarray(q) * np.asarray(q_star), axis=-1))
    return 2.0 * np.arccos(np.clip(dot, 0.0, 1.0))


# -- plain-float 3-vectors: the 1 kHz paths, where numpy's per-call overhead on 3 numbers dominates --------
def norm3(x: float, y: float, z: float) -> float:
    """Euclidean norm of a 3-vector given as floats."""
    return math.sqrt(x * x + y * y + z * z)


def bounded3(vector: Sequence[float], limit: float) -> tuple[float, float, float]:
    """``vector`` (3 floats) scaled down to norm ``limit`` if longer, as a tuple."""
    return bounded_xyz(*vector, limit)


def bounded_xyz(x: float, y: float, z: float, limit: float) -> tuple[float, float, float]:
    """:func:`bounded3` on three floats (the compiled kernels inline it)."""
    norm = math.sqrt(x * x + y * y + z * z)
    if norm <= limit:
        return x, y, z
    scale = limit / norm
    return x * scale, y * scale, z * scale
