"""Timing records of the fixed-period loop: per tick, append-only, cheap.

Definitions (times relative to the run's start ``t0``, in seconds):

* ``deadline = slot * h`` — the tick's absolute deadline on the loop's axis;
* *lateness* ``= start - deadline`` — how late the tick woke;
* *actual period* ``= start[k] - start[k-1]``;
* *period error* ``= actual period - h * (slot[k] - slot[k-1])`` (signed;
  summaries use its absolute value); with absolute deadlines it equals
  ``lateness[k] - lateness[k-1]``, so it never accumulates;
* stage durations: each stamp minus the one before, in :data:`STAGES` order.

In lockstep the deadlines are virtual: lateness and period error are NaN and
only the stage durations, the wall-clock periods and ``wall_s`` mean anything.
"""

from __future__ import annotations

import math
from array import array
from dataclasses import dataclass
from enum import Enum

import numpy as np

from hil_bench.types import FloatArray

__all__ = ["STAGES", "Percentiles", "TickTiming", "TimeMode", "TimingRecord", "TimingSummary"]

STAGES = ("acquire", "detect", "control", "send", "advance", "log")
"""Stage names in tick order; each is timed from the end of the one before."""
STAMPS = ("start_s", "acquired_s", "detected_s", "controlled_s", "sent_s", "advanced_s", "end_s")
"""Record columns of clock readings, in tick order (``start_s`` = woken)."""


class TimeMode(Enum):
    """How the loop paces itself."""

    LOCKSTEP = "lockstep"  # no waits; the driver's plant advances h per tick
    REALTIME = "realtime"  # wait for each absolute deadline on the clock


@dataclass(slots=True)
class TickTiming:
    """The timings of one tick as ``on_tick`` sees them (before the log stage).

    Built every tick, so a plain slotted dataclass: a frozen one's ``__init__`` costs
    about 8 times as much (issue 16). Treat it as read-only.

    Attributes:
        start_s: when the tick woke, relative to the run's start, s.
        lateness_s: ``start - deadline``, s; NaN in lockstep.
        period_s: wall time since the previous tick woke, s; NaN on the first.
        period_error_s: ``period_s`` minus nominal, s; NaN on the first and in lockstep.
        acquire_s, detect_s, control_s, send_s, advance_s: stage durations, s.
        skipped_before: deadlines skipped just before this tick because the
            previous tick overran (0 normally).
    """

    start_s: float
    lateness_s: float
    period_s: float
    period_error_s: float
    acquire_s: float
    detect_s: float
    control_s: float
    send_s: float
    advance_s: float
    skipped_before: int


@dataclass(frozen=True, slots=True)
class Percentiles:
    """p50 / p99 / max of a timing quantity, s (NaN when there are no values)."""

    p50_s: float
    p99_s: float
    max_s: float

    @classmethod
    def of(cls, values_s: FloatArray) -> Percentiles:
        """Percentiles (numpy's linear interpolation) of the finite ``values_s``, s."""
        finite = values_s[np.isfinite(values_s)]
        if finite.size == 0:
            return cls(math.nan, math.nan, math.nan)
        p50, p99 = np.percentile(finite, [50.0, 99.0])
        return cls(float(p50), float(p99), float(finite.max()))


@dataclass(frozen=True, slots=True)
class TimingSummary:
    """Timing figures of a run; see the module docstring for the definitions.

    ``period_error`` is of ``|period error|``; ``lateness`` of ``start - deadline``.
    """

    mode: TimeMode
    period_s: float
    ticks: int
    overruns: int
    skipped_deadlines: int
    wall_s: float
    period: Percentiles
    period_error: Percentiles
    lateness: Percentiles
    stages: dict[str, Percentiles]


class TimingRecord:
    """Per-tick clock readings, append-only (``array``, no numpy per tick).

    Columns: ``slot`` (deadline number), ``deadline_s`` and the :data:`STAMPS`,
    all relative to ``t0_s`` (the run's start on the clock's axis). The float
    columns are kept interleaved, one tick's ``deadline_s`` and stamps after
    another, so that a tick is one append.
    """

    _WIDTH = 1 + len(STAMPS)  # deadline_s, then the stamps

    def __init__(self, period_s: float, mode: TimeMode, *, stamps: bool = True) -> None:
        self.period_s = period_s
        self.mode = mode
        self.t0_s = math.nan
        self.overruns = 0
        self.skipped_deadlines = 0
        self.slot: array[int] = array("q")
        self._values: array[float] = array("d")  # (ticks, _WIDTH), row-major
        #: whether the deadlines and stamps are kept (64 bytes a tick), or only the slots
        #: (8), for a caller that logs the timings it needs itself
        self.stamps = stamps

    def __len__(self) -> int:
        return len(self.slot)

    def append(self, slot: int, deadline_s: float, stamps: tuple[float, ...]) -> None:
        """Add one tick; ``stamps`` relative to ``t0_s`` in :data:`STAMPS` order (only
        the slot, for a record made with ``stamps=False``)."""
        if self.stamps:
            if len(stamps) != self._WIDTH - 1:
                raise ValueError(f"{len(stamps)} stamps for {self._WIDTH - 1} columns")
            self._values.append(deadline_s)
            self._values.extend(stamps)
        self.slot.append(slot)

    def truncate(self) -> None:
        """Cut every column to the shortest (after an interrupt mid-append)."""
        if not self.stamps:
            return
        n = min(len(self.slot), len(self._values) // self._WIDTH)
        del self.slot[n:]
        del self._values[n * self._WIDTH :]

    def column(self, name: str) -> FloatArray:
        """A float64 copy of a column: ``slot``, ``deadline_s`` or one of :data:`STAMPS`."""
        if name == "slot":
            slots: FloatArray = np.array(self.slot, dtype=np.float64)
            return slots
        if not self.stamps:
            raise ValueError(f"column {name!r}: this record keeps only the slots (stamps=False)")
        index = 0 if name == "deadline_s" else 1 + STAMPS.index(name)
        n = len(self.slot)
        table = np.frombuffer(self._values, dtype=np.float64)[: n * self._WIDTH]
        values: FloatArray = table.reshape(n, self._WIDTH)[:, index].copy()
        return values

    def stage_durations_s(self) -> dict[str, FloatArray]:
        """Per-stage durations, s, keyed by :data:`STAGES`."""
        stamps = [self.column(name) for name in STAMPS]
        return {s: b - a for s, a, b in zip(STAGES, stamps[:-1], stamps[1:], strict=True)}

    def actual_period_s(self) -> FloatArray:
        """``start[k] - start[k-1]``, s (one shorter than the record)."""
        return np.diff(self.column("start_s"))

    def lateness_s(self) -> FloatArray:
        """``start - deadline`` per tick, s; NaN in lockstep."""
        if self.mode is TimeMode.LOCKSTEP:
            return np.full(len(self), math.nan)
        return self.column("start_s") - self.column("deadline_s")

    def period_error_s(self) -> FloatArray:
        """Actual period minus nominal (``h`` times the slots moved), s; NaN in lockstep."""
        if self.mode is TimeMode.LOCKSTEP:
            return np.full(max(len(self) - 1, 0), math.nan)
        return self.actual_period_s() - self.period_s * np.diff(self.column("slot"))

    def summary(self) -> TimingSummary:
        """p50 / p99 / max of the period, |period error|, lateness and each stage."""
        start, end = self.column("start_s"), self.column("end_s")
        return TimingSummary(
            mode=self.mode,
            period_s=self.period_s,
            ticks=len(self),
            overruns=self.overruns,
            skipped_deadlines=self.skipped_deadlines,
            wall_s=float(end[-1] - start[0]) if len(self) else 0.0,
            period=Percentiles.of(self.actual_period_s()),
            period_error=Percentiles.of(np.abs(self.period_error_s())),
            lateness=Percentiles.of(self.lateness_s()),
            stages={k: Percentiles.of(v) for k, v in self.stage_durations_s().items()},
        )
