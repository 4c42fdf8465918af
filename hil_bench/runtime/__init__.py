"""The controller process's runtime: the fixed-period loop and its timing records.

:mod:`hil_bench.runtime.loop` runs the ticks (the only place that owns time),
:mod:`hil_bench.runtime.timing` records them; clocks are in :mod:`hil_bench.clock`.
See ``docs/loop.md``.
"""

from .loop import FixedPeriodLoop, LoopResult, StopReason, Tick, TickOutcome
from .timing import STAGES, Percentiles, TickTiming, TimeMode, TimingRecord, TimingSummary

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
