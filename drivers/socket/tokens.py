"""Tokens of the ``hilbench/1`` protocol: limits, error codes, numbers, the one error class.

Pure functions; see :mod:`drivers.socket.protocol` for whole messages.
"""

from __future__ import annotations

import math
import re

from hil_bench.errors import ProtocolError
from hil_bench.types import Vector3

VERSION = "hilbench/1"
MAX_LINE_BYTES = 1024
"""Longest line, newline included, bytes; longer lines are refused (``oversized``).

A full simulation STATE with round-trip-exact floats and ground truth needs about 600
bytes; every request this client sends is under 128 bytes (a V+ string)."""
MAX_SEQ = 2**31 - 1
"""Largest sequence number (a V+ or PLC 32-bit integer)."""
MAX_VELOCITY_MM_S = 1.0e5
"""Largest |component| of a VEL set-point the protocol carries, mm/s (the robot clamps lower)."""
MAX_ALTER_MM = 1.0e3
"""Largest |component| of an ALTER displacement, mm per trajectory cycle."""
MAX_PERIOD_S = 10.0
"""Longest lockstep period a HELLO may ask for, s."""

# error codes (the second token of an ERR's payload)
MALFORMED, TRUNCATED, OVERSIZED, UNKNOWN_VERB = "malformed", "truncated", "oversized", "unknown"
RANGE, NONFINITE, STALE, NOT_ENABLED = "range", "nonfinite", "stale", "not_enabled"
LIFECYCLE, BUSY, VERSION_MISMATCH, INTERNAL = "lifecycle", "busy", "version", "internal"
AUTH_FAILED = "auth"
ERROR_CODES = (
    MALFORMED,
    TRUNCATED,
    OVERSIZED,
    UNKNOWN_VERB,
    RANGE,
    NONFINITE,
    STALE,
    NOT_ENABLED,
    LIFECYCLE,
    BUSY,
    VERSION_MISMATCH,
    INTERNAL,
    AUTH_FAILED,
)

_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_INTEGER = re.compile(r"-?\d{1,10}")
_NONFINITE = frozenset({"nan", "inf", "infinity"})


class MessageError(ProtocolError):
    """A line that is not a valid message.

    Attributes:
        code: one of :data:`ERROR_CODES` (``malformed``, ``range``, ...).
        re: the ``seq`` of the offending message if it could be read, else -1.
    """

    def __init__(self, code: str, text: str, re: int = -1) -> None:
        super().__init__(f"{code}: {text}")
        self.code = code
        self.text = text
        self.re = re


# -- tokens ----------------------------------------------------------------------------------
def fmt_float(value: float) -> str:
    """A finite float as the shortest decimal that reads back exactly."""
    if not math.isfinite(value):
        raise MessageError(NONFINITE, f"cannot send the non-finite number {value!r}")
    return repr(float(value))


def fmt_vector(values: tuple[float, ...]) -> str:
    """``a b c``: floats joined by single spaces."""
    return " ".join(fmt_float(v) for v in values)


def parse_float(token: str, what: str, re: int = -1) -> float:
    """A decimal number; ``nan``/``inf`` and overflow are ``nonfinite``, others ``malformed``.

    ``float()`` does the parsing; the only spellings it takes that the protocol does
    not are digit-group underscores, surrounding whitespace and the words nan/inf,
    so those are refused after it.
    """
    try:
        value = float(token)
    except ValueError:
        raise MessageError(MALFORMED, f"{what} {token!r} is not a number", re) from None
    if "_" in token or token != token.strip():
        raise MessageError(MALFORMED, f"{what} {token!r} is not a number", re)
    if not math.isfinite(value):
        if token.lstrip("+-").lower() in _NONFINITE:
            raise MessageError(NONFINITE, f"{what} {token!r} is not finite", re)
        if _NUMBER.fullmatch(token) is None:
            raise MessageError(MALFORMED, f"{what} {token!r} is not a number", re)
        raise MessageError(NONFINITE, f"{what} {token!r} overflows", re)
    return value


def parse_int(token: str, what: str, low: int, high: int, re: int = -1) -> int:
    """A decimal integer in ``low .. high`` (else ``range``)."""
    if _INTEGER.fullmatch(token) is None:
        raise MessageError(MALFORMED, f"{what} {token!r} is not an integer", re)
    value = int(token)
    if not low <= value <= high:
        raise MessageError(RANGE, f"{what} {value} is outside {low}..{high}", re)
    return value


def parse_vector(tokens: list[str], what: str, limit: float, re: int) -> Vector3:
    x, y, z = (parse_float(t, what, re) for t in tokens)
    for v in (x, y, z):
        if abs(v) > limit:
            raise MessageError(RANGE, f"{what} component {v!r} exceeds {limit!r}", re)
    return x, y, z
