"""Validation of user input, with one error wording.

Every check raises ``ValueError`` (``TypeError`` for a value of the wrong kind) with a message
that names the owner and the parameter, shows the value, and states the valid range::

    Sine.frequency must be >= 0.0 and finite, got -1.0
"""

from __future__ import annotations

import math
import numbers

__all__ = ["check_count", "check_range", "check_real"]


def check_real(
    owner: str, name: str, value, *, low: float | None = None, strict: bool = False, high: float | None = None
) -> float:
    """``value`` as a float, or ValueError naming ``owner.name``, the value and the valid range.

    The value must be finite, ``> low`` (``strict``) or ``>= low`` when ``low`` is given, and
    ``< high`` when ``high`` is given.
    """
    bounds = ([f"{'>' if strict else '>='} {low}"] if low is not None else []) + (
        [f"< {high}"] if high is not None else []
    )
    valid = " and ".join(bounds + ["finite"])
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{owner}.{name} must be a real number ({valid}), got {value!r}") from None
    below = low is not None and (x <= low if strict else x < low)
    if isinstance(value, bool) or not math.isfinite(x) or below or (high is not None and x >= high):
        raise ValueError(f"{owner}.{name} must be {valid}, got {value!r}")
    return x


def check_count(owner: str, name: str, value) -> int:
    """``value`` as an int ``>= 1``, or ValueError naming ``owner.name``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise ValueError(f"{owner}.{name} must be an integer >= 1, got {value!r}")
    return int(value)


def check_range(owner: str, name: str, value, *, low: float | None = None) -> tuple[float, float]:
    """A ``(low, high)`` pair of finite floats with ``low <= high`` (and both ``>= low``)."""
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise ValueError(f"{owner}.{name} must be a (low, high) pair, got {value!r}") from None
    lo = check_real(owner, f"{name}[0]", lo, low=low)
    hi = check_real(owner, f"{name}[1]", hi, low=low)
    if lo > hi:
        raise ValueError(f"{owner}.{name} must have low <= high, got {value!r}")
    return lo, hi
