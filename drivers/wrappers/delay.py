"""The base of the delay wrappers (camera delay, command delay)."""

from __future__ import annotations

import time
from abc import abstractmethod
from collections.abc import Callable
from typing import ClassVar

from ..base import Driver
from .base import DriverWrapper
from .draws import stream
from .timebase import Timebase

__all__ = ["DelayWrapper"]


class DelayWrapper(DriverWrapper):
    """A wrapper that delays each message on one channel by ``latency_s`` plus a jitter.

    The jitter is drawn uniformly from ``[0, jitter_s]``. In lockstep both
    durations must be whole samples and the jitter is whole samples; in real time
    they are seconds on ``clock``. Time counts one sample per ``advance``.

    Args:
        inner: the wrapped driver.
        latency_s: fixed delay, s (>= 0).
        jitter_s: largest extra delay, s (>= 0).
        period_s: the loop's sampling period, s.
        seed: seed of the jitter draws.
        clock: monotonic seconds, real time only.
    """

    #: the name of the jitter draws (:func:`~drivers.wrappers.draws.stream`)
    draws: ClassVar[str]

    def __init__(
        self,
        inner: Driver,
        *,
        latency_s: float = 0.0,
        jitter_s: float = 0.0,
        period_s: float,
        seed: int = 0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        super().__init__(inner)
        self._time = Timebase(self.name, lockstep=inner.lockstep, period_s=period_s, clock=clock)
        self._latency = self._time.span("latency_s", latency_s)
        self._jitter = self._time.span("jitter_s", jitter_s)
        self._rng = stream(seed, self.draws)
        self._setup()

    @abstractmethod
    def _setup(self) -> None:
        """Make the channel this wrapper delays (the last step of ``__init__``)."""

    def _now_and_due(self) -> tuple[float, float]:
        """Now, and when a message sent now arrives (one jitter drawn)."""
        now = self._time.now()
        return now, now + self._latency + self._time.jitter(self._rng, self._jitter)

    def _advance(self, period_s: float) -> None:
        self.inner.advance(period_s)
        self._time.tick()
