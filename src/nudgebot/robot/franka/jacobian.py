"""The FR3's EE Jacobian compiled (numba, cached on disk): Jᵀ (7, 6) at the EE point in base axes and the EE
twist J q̇, from the joint angles, Franka's DH parameters (:data:`nudgebot.robot.franka.kinematics.FR3_DH`)
and the EE point in the flange frame (``F_T_EE``'s translation); with them, in the same call, the EE
position and orientation from libfranka's ``O_T_EE`` (:func:`ee_state_into`, the adapter's per-state read).

It is what ``Model.zero_jacobian(state)`` gives (the same nominal kinematics), without a call into
libfranka's model each cycle; :func:`nudgebot.robot.franka.kinematics.fr3_frames` is the reference it is
tested against, and libfranka's model on franky-sim's FR3 as well."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from nudgebot.robot.franka.kinematics import FR3_DH

__all__ = ["ee_jacobian_t", "ee_state_into"]

_DH = np.array(FR3_DH)  # (8, 3): (a m, d m, α rad) of joints 1..7, then the flange


@njit(cache=True, error_model="numpy")
def ee_jacobian_t(q, qd, tool_offset_m, jac_t, twist):
    """Fill ``jac_t`` (7, 6) with Jᵀ (row i: joint i's [v; ω] column of J, base axes, at the EE point) and
    ``twist`` (6,) [v m/s, ω rad/s] base axes with J q̇, for q (7,) rad, q̇ (7,) rad/s and the EE point
    ``tool_offset_m`` (3,) m in the flange frame. Modified DH: frame i = frame i−1 · RotX(α) TransX(a)
    RotZ(q_i) TransZ(d), and joint i turns about frame i's z axis."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    px, py, pz = 0.0, 0.0, 0.0
    for i in range(8):
        a, d, alpha = _DH[i, 0], _DH[i, 1], _DH[i, 2]
        theta = q[i] if i < 7 else 0.0
        ca, sa, ct, st = math.cos(alpha), math.sin(alpha), math.cos(theta), math.sin(theta)
        # the link's rotation (columns) and translation in the previous frame
        l00, l01, l02 = ct, -st, 0.0
        l10, l11, l12 = st * ca, ct * ca, -sa
        l20, l21, l22 = st * sa, ct * sa, ca
        tx, ty, tz = a, -d * sa, d * ca
        px, py, pz = (px + r00 * tx + r01 * ty + r02 * tz, py + r10 * tx + r11 * ty + r12 * tz,
                      pz + r20 * tx + r21 * ty + r22 * tz)
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = (
            r00 * l00 + r01 * l10 + r02 * l20, r00 * l01 + r01 * l11 + r02 * l21, r00 * l02 + r01 * l12 + r02 * l22,
            r10 * l00 + r11 * l10 + r12 * l20, r10 * l01 + r11 * l11 + r12 * l21, r10 * l02 + r11 * l12 + r12 * l22,
            r20 * l00 + r21 * l10 + r22 * l20, r20 * l01 + r21 * l11 + r22 * l21, r20 * l02 + r21 * l12 + r22 * l22)
        if i < 7:  # joint i's axis and origin, held in its row until the EE point is known
            jac_t[i, 0], jac_t[i, 1], jac_t[i, 2] = px, py, pz
            jac_t[i, 3], jac_t[i, 4], jac_t[i, 5] = r02, r12, r22
    ox, oy, oz = tool_offset_m[0], tool_offset_m[1], tool_offset_m[2]
    ex = px + r00 * ox + r01 * oy + r02 * oz
    ey = py + r10 * ox + r11 * oy + r12 * oz
    ez = pz + r20 * ox + r21 * oy + r22 * oz
    for k in range(6):
        twist[k] = 0.0
    for i in range(7):
        dx, dy, dz = ex - jac_t[i, 0], ey - jac_t[i, 1], ez - jac_t[i, 2]
        zx, zy, zz = jac_t[i, 3], jac_t[i, 4], jac_t[i, 5]
        jac_t[i, 0], jac_t[i, 1], jac_t[i, 2] = zy * dz - zz * dy, zz * dx - zx * dz, zx * dy - zy * dx
        w = qd[i]
        for k in range(6):
            twist[k] += jac_t[i, k] * w


@njit(cache=True, error_model="numpy", inline="always")
def quat_of_rotation(m00, m10, m20, m01, m11, m21, m02, m12, m22):
    """The unit quaternion (w, x, y, z), w >= 0, of the rotation matrix R (R[r][c] = m{rc}): Shepperd's
    method."""
    trace = m00 + m11 + m22
    if trace >= m00 and trace >= m11 and trace >= m22:
        s = 2.0 * math.sqrt(1.0 + trace)
        w, x, y, z = 0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s
    elif m00 >= m11 and m00 >= m22:
        s = 2.0 * math.sqrt(1.0 + m00 - m11 - m22)
        w, x, y, z = (m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s
    elif m11 >= m22:
        s = 2.0 * math.sqrt(1.0 + m11 - m00 - m22)
        w, x, y, z = (m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s
    else:
        s = 2.0 * math.sqrt(1.0 + m22 - m00 - m11)
        w, x, y, z = (m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if w < 0.0:
        n = -n
    return w / n, x / n, y / n, z / n


@njit(cache=True, error_model="numpy")
def ee_state_into(read, tool, ee, jac_t):
    """The robot state's EE buffers from one libfranka state ``read`` (30,): q (7,) rad, q̇ (7,) rad/s and
    ``O_T_EE`` (16,) (column-major: R[r][c] = pose[4c + r]). ``tool`` (5,): the EE point (3,) m in the
    flange frame, then (cos, sin) of half the tool frame's turn about its own z axis: q ⊗ (c, 0, 0, s).
    Fills ``ee`` (13,): position (3,) m and quaternion (4,) wxyz, w >= 0, base frame, then the twist (6,)
    [v m/s, ω rad/s]; and ``jac_t`` (7, 6) as :func:`ee_jacobian_t`. The quaternion by
    :func:`quat_of_rotation`."""
    pose = read[14:]
    ee[0], ee[1], ee[2] = pose[12], pose[13], pose[14]
    w, x, y, z = quat_of_rotation(pose[0], pose[1], pose[2], pose[4], pose[5], pose[6], pose[8], pose[9], pose[10])
    c, s = tool[3], tool[4]
    ee[3], ee[4], ee[5], ee[6] = w * c - z * s, x * c + y * s, y * c - x * s, z * c + w * s
    ee_jacobian_t(read[:7], read[7:14], tool[:3], jac_t, ee[7:13])
