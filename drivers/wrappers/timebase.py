"""Time for the wrappers: whole samples in lockstep, seconds on a clock in real time.

Wrappers take durations in seconds. In lockstep a :class:`Timebase` turns them
into whole samples (``round(duration_s / period_s)``, refusing a duration that is
not a whole number of periods) and counts one sample per ``advance``; in real
time it keeps seconds and reads an injected monotonic clock. Windows of time
(``(start_s, length_s)``) count from activation in real time and from the first
sample in lockstep.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable, Iterable

from hil_bench.errors import ConfigError

__all__ = ["Timebase", "Window"]

Window = tuple[float, float]
"""A window of time ``(start_s, length_s)``, s."""

_WHOLE_TOL = 1e-6  # samples


class Timebase:
    """Now and spans in one unit: samples (lockstep) or seconds (real time).

    Args:
        owner: the wrapper's name, for messages.
        lockstep: whether the wrapped driver is lockstep.
        period_s: the loop's sampling period, s (> 0).
        clock: monotonic seconds; read in real time only.
    """

    def __init__(
        self, owner: str, *, lockstep: bool, period_s: float, clock: Callable[[], float]
    ) -> None:
        if not (math.isfinite(period_s) and period_s > 0.0):
            raise ConfigError(f"{owner}: period_s = {period_s!r}: must be finite and > 0")
        self.owner = owner
        self.lockstep = lockstep
        self.period_s = period_s
        self._clock = clock
        self._samples = 0
        self._start_s = 0.0

    def span(self, what: str, duration_s: float) -> float:
        """``duration_s`` in this unit; in lockstep it must be whole samples.

        Raises:
            ConfigError: not finite and >= 0, or (lockstep) not a whole number of periods.
        """
        if not (math.isfinite(duration_s) and duration_s >= 0.0):
            raise ConfigError(f"{self.owner}: {what} = {duration_s!r} s: must be finite and >= 0")
        if not self.lockstep:
            return duration_s
        samples = duration_s / self.period_s
        if abs(samples - round(samples)) > _WHOLE_TOL:
            raise ConfigError(
                f"{self.owner}: {what} = {duration_s * 1e3:g} ms is not a whole number"
                f" of {self.period_s * 1e3:g} ms periods"
            )
        return float(round(samples))

    def windows(self, what: str, windows_s: Iterable[Window]) -> tuple[Window, ...]:
        """Each ``(start_s, length_s)`` in this unit (see :meth:`span`)."""
        return tuple(
            (self.span(f"{what} start_s", start_s), self.span(f"{what} length_s", length_s))
            for start_s, length_s in windows_s
        )

    def start(self) -> None:
        """Mark activation: windows count from here in real time."""
        self._start_s = self._clock()

    def tick(self) -> None:
        """One sample passed (call on each ``advance``)."""
        self._samples += 1

    def now(self) -> float:
        """Samples counted so far (lockstep) or the clock's seconds (real time)."""
        return float(self._samples) if self.lockstep else self._clock()

    def within(self, windows: tuple[Window, ...]) -> bool:
        """Whether now (since the start) lies in one of ``windows`` (this unit)."""
        if not windows:
            return False
        now = float(self._samples) if self.lockstep else self._clock() - self._start_s
        return any(start <= now < start + length for start, length in windows)

    def jitter(self, rng: random.Random, jitter: float) -> float:
        """A delay drawn uniformly from ``[0, jitter]`` (whole samples in lockstep)."""
        if jitter <= 0.0:
            return 0.0
        if self.lockstep:
            return float(rng.randint(0, int(jitter)))
        return rng.uniform(0.0, jitter)
