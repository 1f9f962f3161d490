"""libfranka's side of the FR3 adapter: importing pylibfranka, its errors on one line, its column-major
poses."""

from __future__ import annotations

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
    (16 floats, libfranka's ``O_T_EE``: R[r][c] = pose[4c + r]). Shepperd's method."""
    from nudgebot.robot.franka.jacobian import quat_of_rotation  # on use: numba loads with the arm

    return quat_of_rotation(*(float(pose[k]) for k in (0, 1, 2, 4, 5, 6, 8, 9, 10)))
