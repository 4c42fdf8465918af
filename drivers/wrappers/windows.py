"""The base of the wrappers that act in windows of time (freeze, burst)."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable

from ..base import Driver
from .base import DriverWrapper
from .channel import CameraChannel
from .timebase import Timebase, Window

__all__ = ["WindowedWrapper"]


class WindowedWrapper(DriverWrapper):
    """A wrapper active during windows ``(start_s, length_s)`` of time.

    In lockstep a window covers whole samples (it counts from the first sample,
    one per ``advance``; ``start_s`` and ``length_s`` must be whole periods); in
    real time it covers seconds on ``clock`` from activation. A sample ``k`` (the
    read at time ``t``) is inside when ``start <= k < start + length``.

    Args:
        inner: the wrapped driver.
        windows_s: the windows, ``(start_s, length_s)`` each, s.
        period_s: the loop's sampling period, s.
        clock: monotonic seconds, real time only.
    """

    def __init__(
        self,
        inner: Driver,
        *,
        windows_s: Iterable[Window],
        period_s: float,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        super().__init__(inner)
        self._time = Timebase(self.name, lockstep=inner.lockstep, period_s=period_s, clock=clock)
        self._windows = self._time.windows("window", windows_s)
        self._camera = CameraChannel()

    def in_window(self) -> bool:
        """Whether now lies inside one of the windows."""
        return self._time.within(self._windows)

    def _activate(self) -> None:
        self.inner.activate()
        self._time.start()

    def _advance(self, period_s: float) -> None:
        self.inner.advance(period_s)
        self._time.tick()
