"""Checks of controller parameters, shared by every ADRC part.

Each check returns the value as a float or raises
:class:`hil_bench.errors.ParameterError` whose message starts with the
parameter's name. NaN and infinities are refused everywhere.
"""

from __future__ import annotations

import math

from hil_bench.errors import ParameterError


def check_finite(name: str, value: float) -> float:
    """Return ``value`` as a float; refuse a non-number, NaN or an infinity."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(name, value, "must be a real number")
    number = float(value)
    if not math.isfinite(number):
        raise ParameterError(name, value, "must be finite (not NaN or infinite)")
    return number


def check_positive(name: str, value: float) -> float:
    """Return ``value``; refuse anything that is not finite and ``> 0``."""
    number = check_finite(name, value)
    if number <= 0.0:
        raise ParameterError(name, value, "must be > 0")
    return number


def check_alpha(name: str, value: float) -> float:
    """Return ``value``; refuse anything outside the open interval ``(0, 1)``."""
    number = check_finite(name, value)
    if not 0.0 < number < 1.0:
        raise ParameterError(name, value, "must be in the open interval (0, 1)")
    return number


def check_nonzero(name: str, value: float) -> float:
    """Return ``value``; refuse zero (and NaN / infinities)."""
    number = check_finite(name, value)
    if number == 0.0:
        raise ParameterError(name, value, "must not be 0")
    return number
