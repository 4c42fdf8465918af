"""Camera delay: each frame arrives a fixed latency plus a random jitter after capture."""

from __future__ import annotations

import time
from collections.abc import Callable

from ..base import Driver
from ..types import Observation
from .base import DriverWrapper
from .channel import CameraChannel
from .draws import stream
from .timebase import Timebase

__all__ = ["CameraDelay"]


class CameraDelay(DriverWrapper):
    """Delay the camera part of each observation by ``latency_s`` plus a jitter.

    A frame is captured (``inner`` is read) on every read; it arrives
    ``latency_s`` plus a delay drawn uniformly from ``[0, jitter_s]`` later and is
    delivered by the camera channel's rule (:mod:`drivers.wrappers.channel`): the
    robot state and truth are those of now. In lockstep both durations must be
    whole samples and the jitter is whole samples.

    Args:
        inner: the wrapped driver.
        latency_s: fixed delay, s (>= 0).
        jitter_s: largest extra delay, s (>= 0).
        period_s: the loop's sampling period, s.
        seed: seed of the jitter draws.
        clock: monotonic seconds, real time only.
    """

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
        self._rng = stream(seed, "camera_delay")
        self._camera = CameraChannel()

    def _read(self) -> Observation:
        captured = self.inner.read()
        now = self._time.now()
        delay = self._latency + self._time.jitter(self._rng, self._jitter)
        self._camera.send(captured, now + delay)
        return self._camera.deliver(now, captured)

    def _advance(self, period_s: float) -> None:
        self.inner.advance(period_s)
        self._time.tick()
