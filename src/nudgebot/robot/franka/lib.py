"""libfranka's side of the FR3 adapter: importing pylibfranka, its errors on one line, its column-major
poses."""

from __future__ import annotations

import math

from nudgebot.errors import NudgebotError

__all__ = ["import_pylibfranka", "one_line_cause", "quat_from_column_major"]


def import_pylibfranka():
    """The pylibfranka module, imported on first use (the package works without it)."""
    try:
        import pylibfranka
    except ImportError as exc:
        raise NudgebotError(f"FrankaRobot needs pylibfranka (pip install pylibfranka): {exc}") from None
    return pylibfranka


def one_line_cause(exc: BaseException) -> str:
    """The exception's message on one line."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text.removeprefix("libfranka: ")


def quat_from_column_major(pose: list[float]) -> tuple[float, float, float, float]:
    """The unit quaternion (w, x, y, z), w >= 0, of the rotation in a column-major homogeneous transform
    (16 floats, libfranka's ``O_T_EE``: R[r][c] = pose[4c + r]). Shepperd's method on plain floats."""
    m00, m10, m20, m01, m11, m21, m02, m12, m22 = (pose[0], pose[1], pose[2], pose[4], pose[5], pose[6], pose[8],
                                                   pose[9], pose[10])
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
