"""Clocks for the fixed-period loop: the real monotonic one and a fake for tests.

The loop is the only user of a clock (controllers and drivers get ``h`` and
timestamps). A clock tells the time and waits until a deadline; both on one
monotonic axis in seconds whose origin means nothing.

* :class:`MonotonicClock` reads :func:`time.perf_counter` (monotonic, the
  highest resolution Python has) and waits in two phases: it sleeps until
  ``spin_s`` before the deadline, then busy-waits the rest, because a sleep
  alone wakes tens to hundreds of microseconds late.
* :class:`FakeClock` is advanced by hand; waiting jumps straight to the
  deadline, so a test of the real-time path never sleeps.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Protocol, runtime_checkable

from hil_bench.errors import ConfigError

__all__ = ["Clock", "FakeClock", "MonotonicClock", "next_slot"]


@runtime_checkable
class Clock(Protocol):
    """What the loop needs of a clock."""

    def now_s(self) -> float:
        """The current time, s, monotonic."""
        ...

    def wait_until_s(self, deadline_s: float) -> float:
        """Return at or just after ``deadline_s`` (at once if it passed); returns ``now_s()``."""
        ...


class MonotonicClock:
    """The real clock: :func:`time.perf_counter`, with sleep-then-spin waits.

    Args:
        spin_s: how long before a deadline to stop sleeping and busy-wait, s.
            ``0`` sleeps the whole way (cheap on CPU, late by the OS's wake-up
            latency). The default, 1 ms, covers the usual Linux wake-up
            latency at the cost of about 1 ms of CPU per tick.
        now: the time source (injected for tests), s.
        sleep: the sleep function (injected for tests), s.
    """

    def __init__(
        self,
        spin_s: float = 1e-3,
        *,
        now: Callable[[], float] = time.perf_counter,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if not (math.isfinite(spin_s) and spin_s >= 0.0):
            raise ConfigError(f"spin_s = {spin_s!r}: must be finite and >= 0")
        self.spin_s = spin_s
        self._now = now
        self._sleep = sleep

    def now_s(self) -> float:
        """:func:`time.perf_counter`, s."""
        return self._now()

    def wait_until_s(self, deadline_s: float) -> float:
        """Sleep until ``spin_s`` before ``deadline_s``, then spin; returns the wake time, s."""
        now = self._now
        remaining_s = deadline_s - now() - self.spin_s
        if remaining_s > 0.0:
            self._sleep(remaining_s)
        t = now()
        while t < deadline_s:
            t = now()
        return t


class FakeClock:
    """A clock for tests: time moves only when told to.

    Args:
        start_s: the initial time, s.
        step_per_read_s: added after every :meth:`now_s` call (>= 0), so that
            consecutive readings differ and stage timings are non-zero yet
            deterministic.
    """

    def __init__(self, start_s: float = 0.0, step_per_read_s: float = 0.0) -> None:
        if not (math.isfinite(step_per_read_s) and step_per_read_s >= 0.0):
            raise ConfigError(f"step_per_read_s = {step_per_read_s!r}: must be finite and >= 0")
        self._t_s = float(start_s)
        self.step_per_read_s = step_per_read_s
        self.waits = 0  # wait_until_s calls that had to move time forward

    def now_s(self) -> float:
        """The fake time, s; then advances by ``step_per_read_s``."""
        t = self._t_s
        self._t_s += self.step_per_read_s
        return t

    def advance(self, dt_s: float) -> None:
        """Move time forward by ``dt_s`` (>= 0) seconds, e.g. to fake a slow stage."""
        if not dt_s >= 0.0:
            raise ConfigError(f"dt_s = {dt_s!r}: fake time cannot go back")
        self._t_s += dt_s

    def wait_until_s(self, deadline_s: float) -> float:
        """Jump to ``deadline_s`` if it is ahead; never sleeps. Returns the new time."""
        if deadline_s > self._t_s:
            self._t_s = deadline_s
            self.waits += 1
        return self.now_s()


_ROUNDING_S = 1e-9
"""A cycle ending within this of the next deadline is on time (float rounding of k*h), s."""


def next_slot(slot: int, elapsed_s: float, period_s: float) -> int:
    """The deadline slot to run after ``slot`` under the absolute-deadline rule.

    Deadlines are ``t0 + k * period_s``. A cycle (a loop tick, a servo cycle) run in
    ``slot`` that ended ``elapsed_s`` after ``t0`` is followed by ``slot + 1``; if it
    ended after that deadline it overran, and the next slot is the first whose
    deadline is still ahead (the missed ones are skipped, never run back to back).
    A result above ``slot + 1`` is an overrun (the loop and the servo cycle count it).
    """
    following = slot + 1
    if elapsed_s > following * period_s + _ROUNDING_S:
        return max(following + 1, math.floor(elapsed_s / period_s) + 1)
    return following
