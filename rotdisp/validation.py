"""Input checks that fail early with the parameter's name, its value and the allowed range."""
from __future__ import annotations

import math
from collections.abc import Collection


def check_range(name: str, value: float, lo: float = -math.inf, hi: float = math.inf,
                *, lo_open: bool = False, hi_open: bool = False, unit: str = "") -> float:
    """Return ``float(value)`` if it is finite and inside the interval, else raise ``ValueError``.

    The interval is ``[lo, hi]``, with either end open when ``lo_open``/``hi_open``.
    """
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    below = x <= lo if lo_open else x < lo
    above = x >= hi if hi_open else x > hi
    if not math.isfinite(x) or below or above:
        interval = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
        suffix = f" {unit}" if unit else ""
        raise ValueError(f"{name} = {value!r}{suffix} is outside the allowed range {interval}{suffix}")
    return x


def check_int(name: str, value: int, lo: int = 0, hi: int | None = None) -> int:
    """Return ``int(value)`` if it is an integer in ``[lo, hi]``, else raise ``ValueError``."""
    if isinstance(value, bool) or not float(value).is_integer():
        raise ValueError(f"{name} = {value!r} must be an integer")
    x = int(value)
    if x < lo or (hi is not None and x > hi):
        upper = "inf)" if hi is None else f"{hi}]"
        raise ValueError(f"{name} = {value!r} is outside the allowed range [{lo}, {upper}")
    return x


def check_choice(name: str, value: str, choices: Collection[str]) -> str:
    """Return ``value`` if it is one of ``choices``, else raise ``ValueError`` listing them."""
    if value not in choices:
        raise ValueError(f"{name} = {value!r} is not one of {sorted(choices)}")
    return value
