"""The fixed-period loop under its short name: ``from hil_bench.loop import FixedPeriodLoop``.

The code lives in :mod:`hil_bench.runtime` (the loop and its timing records);
this module re-exports its public names. See ``docs/loop.md``.
"""

from hil_bench.runtime import (
    STAGES,
    FixedPeriodLoop,
    LoopResult,
    Percentiles,
    StopReason,
    Tick,
    TickOutcome,
    TickTiming,
    TimeMode,
    TimingRecord,
    TimingSummary,
)

__all__ = [
    "STAGES",
    "FixedPeriodLoop",
    "LoopResult",
    "Percentiles",
    "StopReason",
    "Tick",
    "TickOutcome",
    "TickTiming",
    "TimeMode",
    "TimingRecord",
    "TimingSummary",
]
