"""Clocks for the fixed-period loop: the real monotonic one and a fake for tests.

The loop is the only user of a clock (controllers and drivers get ``h`` and
timestamps). A clock tells the time and waits until a deadline; both on one
monotonic axis in seconds whose origin means nothing.

* :class:`MonotonicClock` reads :func:`time.perf_counter` (monotonic, the
  highest resolution Python has) and waits in two phases: it sleeps until a
  margin before the deadline, then busy-waits the rest, because a sleep alone
  wakes tens of microseconds to milliseconds late. By default the margin is
  learned: a high quantile of the sleeps' own measured overshoot, so it covers
  this machine's wake-up latency now, without spinning longer than it needs.
* :class:`FakeClock` is advanced by hand; waiting jumps straight to the
  deadline, so a test of the real-time path never sleeps.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from hil_bench.errors import ConfigError
from hil_bench.scheduling import is_realtime_thread

__all__ = ["Clock", "FakeClock", "MonotonicClock", "WaitStats", "next_slot"]


@runtime_checkable
class Clock(Protocol):
    """What the loop needs of a clock."""

    def now_s(self) -> float:
        """The current time, s, monotonic."""
        ...

    def wait_until_s(self, deadline_s: float) -> float:
        """Return at or just after ``deadline_s`` (at once if it passed); returns ``now_s()``."""
        ...


@dataclass(frozen=True)
class WaitStats:
    """What a :class:`MonotonicClock`'s waits cost and how late its sleeps woke.

    Attributes:
        waits: waits that had a deadline ahead.
        sleeps: waits that slept (the rest only spun: the deadline was within the margin).
        late_wakes: sleeps that woke after their deadline (the margin was too short).
        margin_s: the spin margin at the end, s (the learned one: while the clock warms
            up, each wait spins at least ``INITIAL_SPIN_S`` or a quarter of the wait).
        overshoot_p50_s, overshoot_p99_s, overshoot_max_s: how late the last
            ``WINDOW`` sleeps woke against what they asked for, s (None without sleeps).
        spin_s: the time spent busy-waiting in all, s (its CPU cost).
        capped_waits: waits of a real-time thread whose spin was cut to
            ``REALTIME_SPIN_SHARE`` of the wait (the margin above longer than that).
    """

    waits: int
    sleeps: int
    late_wakes: int
    margin_s: float
    overshoot_p50_s: float | None
    overshoot_p99_s: float | None
    overshoot_max_s: float | None
    spin_s: float
    capped_waits: int = 0

    def to_dict(self) -> dict[str, Any]:
        """For meta.json."""
        return asdict(self)


class MonotonicClock:
    """The real clock: :func:`time.perf_counter`, with sleep-then-spin waits.

    Args:
        spin_s: a fixed margin before each deadline to stop sleeping and busy-wait,
            s; ``0`` sleeps the whole way (cheap on CPU, late by the OS's wake-up
            latency). ``None`` (the default) learns it from the sleeps' own
            overshoot (how much later than asked they woke):

            * the margin is ``MARGIN_FACTOR`` times the ``SKIP_TOP + 1``-th largest
              overshoot of the last ``WINDOW`` sleeps (the p99.8 of 1024: a late wake
              spoils two periods, so a p99 period needs fewer than 0.5 % late, and
              two stalls of the whole machine, which spinning cannot beat either, do
              not set it; with fewer sleeps seen it skips fewer, none below 512),
              plus ``GUARD_S``, within [``MIN_SPIN_S``, ``MAX_SPIN_S``];
            * it is recomputed after every sleep while fewer than
              ``RECOMPUTE_EVERY`` have been seen, then every ``RECOMPUTE_EVERY``
              sleeps; before a sleep where there is time to spare, else while
              spinning;
            * it starts at ``INITIAL_SPIN_S``, at most a quarter of the first wait;
              until ``WARMUP_SLEEPS`` sleeps (the window) have been seen, each wait
              spins at least that long, at most a quarter of that wait: the largest
              of a few overshoots is no p99.8, and learned from fewer, every new
              largest overshoot made a late tick;
            * after ``SLEEPLESS_RESET_S`` of waits without a sleep (the margin reached
              the period), the window is forgotten and the next wait sleeps half its
              time, so a margin learned in a bad minute does not stay; it costs at
              most a late tick or two each time. A clock not waited on for
              ``IDLE_S`` after a wait returned (a loop that ended, and a new one on
              the same clock) was idle, not sleepless: that time does not count, and
              what it learned is kept.
        now: the time source (injected for tests), s.
        sleep: the sleep function (injected for tests), s.
        realtime: whether the waiting thread runs a real-time policy (injected for
            tests; by default it asks the OS, at a wait the cap would cut). A
            real-time thread spins at most ``REALTIME_SPIN_SHARE`` of a wait (waits under
            ``REALTIME_SPIN_ALL_S`` excepted: a sleep that short would only wake
            late). Linux lets the real-time tasks of a CPU take 95 % of each second
            (``kernel.sched_rt_runtime_us``) and then holds them for the rest, 40-50
            ms; a margin learned up to the period (a slow minute) made a loop spin
            whole periods and hit that. With the cap a loop whose tick takes under
            half its period stays under the budget on its own (it is the CPU's, shared
            with its other real-time tasks).
    """

    INITIAL_SPIN_S = 1e-3
    WINDOW = 1024
    WARMUP_SLEEPS = WINDOW
    IDLE_S = 1.0
    SKIP_TOP = 2
    RECOMPUTE_EVERY = 16
    MARGIN_FACTOR = 1.25
    GUARD_S = 30e-6
    MIN_SPIN_S = 50e-6
    MAX_SPIN_S = 0.1
    SLEEPLESS_RESET_S = 10.0
    REALTIME_SPIN_SHARE = 0.9
    REALTIME_SPIN_ALL_S = 200e-6
    _ROOM_BEFORE_SLEEP_S = 200e-6  # time to spare to recompute before a sleep
    _ROOM_IN_SPIN_S = 100e-6  # ... or while spinning (a partial sort of 1024: ~10-20 us)

    def __init__(
        self,
        spin_s: float | None = None,
        *,
        now: Callable[[], float] = time.perf_counter,
        sleep: Callable[[float], None] = time.sleep,
        realtime: Callable[[], bool] | None = None,
    ) -> None:
        if spin_s is not None and not (math.isfinite(spin_s) and spin_s >= 0.0):
            raise ConfigError(f"spin_s = {spin_s!r}: must be finite and >= 0")
        self.adaptive = spin_s is None
        self.spin_s = self.INITIAL_SPIN_S if spin_s is None else spin_s
        self._now = now
        self._sleep = sleep
        self._realtime = is_realtime_thread if realtime is None else realtime
        self._overshoots_s = np.empty(self.WINDOW)  # the last WINDOW sleeps' (a ring)
        self._samples = 0  # sleeps in the window since it was last forgotten
        self._sleeps = self._waits = self._late = 0
        self._learned_at = 0  # samples when the margin was last recomputed
        self._slept_at_s: float | None = None  # when a wait last slept (or first waited)
        self._returned_at_s = math.inf  # when a wait last returned
        self._spun_s = 0.0
        self._capped = 0  # real-time waits whose spin the cap shortened

    def now_s(self) -> float:
        """:func:`time.perf_counter`, s."""
        return self._now()

    def wait_until_s(self, deadline_s: float) -> float:
        """Sleep until the margin before ``deadline_s``, then spin; returns the wake time, s."""
        now = self._now
        t = now()
        if t >= deadline_s:
            self._returned_at_s = t
            return t
        self._waits += 1
        if self.adaptive:
            if self._slept_at_s is None:
                self.spin_s = min(self.spin_s, 0.25 * (deadline_s - t))
                self._slept_at_s = t
            elif t - self._returned_at_s >= self.IDLE_S:  # idle, not sleepless: not counted
                self._slept_at_s += t - self._returned_at_s
            if t - self._slept_at_s >= self.SLEEPLESS_RESET_S:
                self._samples = self._learned_at = 0
                self.spin_s = 0.5 * (deadline_s - t)
                self._slept_at_s = t
            if self._due() and deadline_s - t - self.spin_s > self._ROOM_BEFORE_SLEEP_S:
                self._recompute()
                t = now()
        margin_s = self.spin_s
        if self.adaptive and self._samples < self.WARMUP_SLEEPS:
            margin_s = max(margin_s, min(self.INITIAL_SPIN_S, 0.25 * (deadline_s - t)))
        left_s = deadline_s - t
        capped_s = self.REALTIME_SPIN_SHARE * left_s
        # (the OS is asked only for a wait the cap would cut; see the docstring)
        if margin_s > capped_s and left_s > self.REALTIME_SPIN_ALL_S and self._realtime():
            margin_s = capped_s
            self._capped += 1
        remaining_s = deadline_s - t - margin_s
        if remaining_s > 0.0:
            self._sleep(remaining_s)
            woke = now()
            self._overshoots_s[self._samples % self.WINDOW] = woke - (t + remaining_s)
            self._samples += 1
            self._sleeps += 1
            self._slept_at_s = t = woke
            if t > deadline_s:
                self._late += 1
        if self.adaptive and self._due() and deadline_s - t > self._ROOM_IN_SPIN_S:
            self._recompute()
            t = now()
        spin_from = t
        while t < deadline_s:
            t = now()
        self._spun_s += t - spin_from
        self._returned_at_s = t
        return t

    def _due(self) -> bool:
        """New overshoot to learn from: after each sleep at first, then every RECOMPUTE_EVERY."""
        new = self._samples - self._learned_at
        return new >= self.RECOMPUTE_EVERY or (new > 0 and self._samples < self.RECOMPUTE_EVERY)

    def _recompute(self) -> None:
        """The margin from the window (a partial sort, ~10-20 us for 1024)."""
        window = self._overshoots_s[: min(self._samples, self.WINDOW)]
        skip = min(self.SKIP_TOP, len(window) * self.SKIP_TOP // self.WINDOW)
        k = max(0, len(window) - 1 - skip)
        high = float(np.partition(window, k)[k])
        margin_s = self.MARGIN_FACTOR * max(high, 0.0) + self.GUARD_S
        self.spin_s = min(self.MAX_SPIN_S, max(self.MIN_SPIN_S, margin_s))
        self._learned_at = self._samples

    def wait_stats(self) -> WaitStats:
        """What the waits so far cost and how late the sleeps woke."""
        ordered = sorted(self._overshoots_s[: min(self._samples, self.WINDOW)].tolist())
        return WaitStats(
            waits=self._waits,
            sleeps=self._sleeps,
            late_wakes=self._late,
            margin_s=self.spin_s,
            overshoot_p50_s=_quantile(ordered, 0.5) if ordered else None,
            overshoot_p99_s=_quantile(ordered, 0.99) if ordered else None,
            overshoot_max_s=ordered[-1] if ordered else None,
            spin_s=self._spun_s,
            capped_waits=self._capped,
        )


def _quantile(ordered: list[float], q: float) -> float:
    """The ``q`` quantile of sorted values (the nearest rank at or above it)."""
    return ordered[min(len(ordered) - 1, max(0, math.ceil(q * len(ordered)) - 1))]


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
