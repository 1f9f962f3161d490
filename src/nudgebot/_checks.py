"""Checks of configuration values and input arrays; each failure names what was expected."""

from __future__ import annotations

import math

import numpy as np

from nudgebot.errors import NudgebotError


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def check_positive(owner: str, **values: float) -> None:
    """Each of ``values`` (``name=value``) is a finite number > 0, else a NudgebotError naming
    ``owner.name``."""
    for name, value in values.items():
        if not (_is_number(value) and value > 0):
            raise NudgebotError(f"{owner}.{name}: expected a finite number > 0, got {value!r}")


def check_nonnegative(owner: str, **values: float) -> None:
    """Each of ``values`` is a finite number >= 0, else a NudgebotError naming ``owner.name``."""
    for name, value in values.items():
        if not (_is_number(value) and value >= 0):
            raise NudgebotError(f"{owner}.{name}: expected a finite number >= 0, got {value!r}")


def positive_fields(config: object, *names: str) -> None:
    """:func:`check_positive` on the named attributes of a configuration dataclass."""
    check_positive(type(config).__name__, **{name: getattr(config, name) for name in names})


def finite_vector(value: object, size: int, what: str) -> np.ndarray:
    """A new float array of shape (size,) with finite entries, else a NudgebotError naming ``what``."""
    try:
        array = np.array(value, dtype=float)  # a copy: the caller keeps its own
    except (TypeError, ValueError):
        raise NudgebotError(f"{what}: expected {size} numbers, got {value!r}") from None
    if array.shape != (size,):
        raise NudgebotError(f"{what}: expected shape ({size},), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise NudgebotError(f"{what}: expected finite values, got {array.tolist()}")
    return array


def plain_floats(values) -> list[float]:
    """Plain rounded floats for messages (no numpy reprs)."""
    return [round(float(v), 3) for v in values]


def check_keys(table, allowed: set[str], where: str) -> None:
    """A NudgebotError naming ``where`` if ``table`` (a parsed file's table) has keys outside ``allowed``."""
    unknown = set(table) - allowed
    if unknown:
        raise NudgebotError(f"{where}: unknown field(s) {sorted(unknown)}; expected some of {sorted(allowed)}")
