"""Seeded random draws: one generator per wrapper and channel, all from one seed."""

from __future__ import annotations

import math
import random

from hil_bench.errors import ConfigError

__all__ = ["chance", "check_rate", "stream"]


def stream(seed: int, name: str) -> random.Random:
    """The generator of the draws called ``name`` (e.g. ``"drop/frames"``) for ``seed``.

    Seeded with the string ``"<name>/<seed>"`` (hashed with SHA-512 by
    :mod:`random`), so it is the same in every process and on every platform, and
    the draws of one wrapper or channel do not shift those of another.
    """
    return random.Random(f"{name}/{seed}")


def chance(rng: random.Random, rate: float) -> bool:
    """True with probability ``rate``; draws nothing when ``rate`` is 0."""
    return rate > 0.0 and rng.random() < rate


def check_rate(owner: str, what: str, rate: float) -> float:
    """``rate`` as a float if it lies in ``[0, 1]``.

    Raises:
        ConfigError: it does not.
    """
    if not (math.isfinite(rate) and 0.0 <= rate <= 1.0):
        raise ConfigError(f"{owner}: {what} = {rate!r}: must be in [0, 1]")
    return float(rate)
