"""Verdicts: a run's numbers against its scenario's ``[expect]`` table, and the exit code.

Each criterion the table sets gives one :class:`Verdict` (measured against limit,
pass or fail); a criterion the run cannot measure (nothing logged for it) fails,
saying so. :func:`exit_code` folds a run into the documented exit status
(docs/verdicts.md):

====  =====================================================
code  meaning
====  =====================================================
0     the run completed and every expectation held
1     an expectation failed
2     an error (a bad scenario, option or link at start-up), or a run that was
      killed before it finished (``hil-bench summarize``)
3     the supervisor stopped the run
130   interrupted (Ctrl-C)
====  =====================================================
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Final

import numpy as np
from numpy.typing import ArrayLike

from hil_bench.telemetry.summary import RunSummary

__all__ = [
    "EXIT_ERROR",
    "EXIT_EXPECTATION",
    "EXIT_INTERRUPTED",
    "EXIT_PASS",
    "EXIT_SUPERVISOR",
    "VERDICT_COLUMNS",
    "Verdict",
    "exit_code",
    "format_verdicts",
    "judge",
]

#: the run-log columns :func:`judge` reads (``read_run_log(path, columns)``)
VERDICT_COLUMNS: Final = frozenset(
    {"sample", "t_s", "error_px", "true_error_px", "e2e_latency_s", "stale"}
)

EXIT_PASS = 0
EXIT_EXPECTATION = 1
EXIT_ERROR = 2
EXIT_SUPERVISOR = 3
EXIT_INTERRUPTED = 130


@dataclass(frozen=True, slots=True)
class Verdict:
    """One criterion: ``measured`` against ``limit`` (both in ``unit``); for
    ``stop_reason`` both are supervisor reasons (``measured`` None: not stopped)."""

    name: str
    measured: float | str | None
    limit: float | str
    unit: str
    passed: bool

    def line(self) -> str:
        """``expect settle_samples: 216 <= 260 samples  pass``."""
        verdict = "pass" if self.passed else "FAIL"
        if isinstance(self.limit, str):
            stopped = "ran to its end" if self.measured is None else f"stopped: {self.measured}"
            return f"expect {self.name}: {stopped}, expected {self.limit}  {verdict}"
        measured = (
            "not measured"
            if self.measured is None
            else (self.measured if isinstance(self.measured, str) else f"{self.measured:.4g}")
        )
        unit = f" {self.unit}" if self.unit else ""
        return f"expect {self.name}: {measured} <= {self.limit:g}{unit}  {verdict}"


#: criterion -> unit (every criterion is an upper limit)
UNITS: Mapping[str, str] = {
    "settle_samples": "samples",
    "settle_s": "s",
    "reach_samples": "samples",
    "final_error_px": "px",
    "tail_rms_px": "px",
    "overshoot_px": "px",
    "peak_control_mm_s": "mm/s",
    "overruns": "",
    "period_p99_us": "us",
    "e2e_latency_p99_ms": "ms",
    "stale_ticks": "ticks",
    "lost_commands": "",
}


def _finite(columns: Mapping[str, ArrayLike], name: str) -> np.ndarray[Any, Any] | None:
    if name not in columns:
        return None
    values = np.asarray(columns[name], dtype=np.float64)
    values = values[np.isfinite(values)]
    return values if values.size else None


def _overshoot_px(columns: Mapping[str, ArrayLike], summary: RunSummary) -> float | None:
    """The largest error after the first entry into the threshold, px."""
    name = "true_error_px" if summary.error_source == "true" else "error_px"
    if name not in columns or summary.samples_to_threshold is None:
        return None
    error = np.asarray(columns[name], dtype=np.float64)
    sample = np.asarray(columns.get("sample", np.arange(error.size)), dtype=np.float64)
    after = error[sample >= summary.samples_to_threshold]
    after = after[np.isfinite(after)]
    return float(after.max()) if after.size else None


def _measured(
    name: str,
    summary: RunSummary,
    columns: Mapping[str, ArrayLike],
    counts: Mapping[str, Any],
) -> float | None:
    if name == "settle_samples":
        return None if summary.samples_to_settle is None else float(summary.samples_to_settle)
    if name == "settle_s":
        t_s = _finite(columns, "t_s")
        if summary.samples_to_settle is None or t_s is None:
            return None
        return float(summary.samples_to_settle) * float(np.median(np.diff(t_s)))
    if name == "reach_samples":
        reached = summary.samples_to_threshold
        return None if reached is None else float(reached)
    if name == "overshoot_px":
        return _overshoot_px(columns, summary)
    if name == "e2e_latency_p99_ms":
        latency = _finite(columns, "e2e_latency_s")
        return None if latency is None else float(np.percentile(latency, 99) * 1e3)
    if name == "stale_ticks":
        stale = _finite(columns, "stale")
        return None if stale is None else float(stale.sum())
    if name == "lost_commands":
        lost = counts.get("lost_commands")
        return None if lost is None else float(lost)
    value = {
        "final_error_px": summary.final_error_px,
        "tail_rms_px": summary.rms_error_tail_px,
        "peak_control_mm_s": summary.peak_control_mm_s,
        "overruns": summary.overruns,
        "period_p99_us": summary.period_p99_us,
    }[name]
    return None if value is None else float(value)


def judge(
    expect: Mapping[str, Any],
    summary: RunSummary,
    columns: Mapping[str, ArrayLike],
    counts: Mapping[str, Any],
    stop_reason: str | None = None,
) -> list[Verdict]:
    """One :class:`Verdict` per criterion ``expect`` sets (``None`` fields are not checked).

    Args:
        expect: the ``[expect]`` table as a mapping (``ExpectSpec.model_dump()``).
        summary: the run's summary.
        columns: the run log's columns.
        counts: the run's counts (``meta.json`` ``counts``).
        stop_reason: the supervisor's reason if it stopped the run.
    """
    verdicts = []
    expected_stop = expect.get("stop_reason")
    if expected_stop is not None:
        passed = stop_reason == expected_stop
        verdicts.append(Verdict("stop_reason", stop_reason, str(expected_stop), "", passed))
    for name, unit in UNITS.items():
        limit = expect.get(name)
        if limit is None:
            continue
        measured = _measured(name, summary, columns, counts)
        passed = measured is not None and math.isfinite(measured) and measured <= limit
        verdicts.append(Verdict(name, measured, float(limit), unit, passed))
    return verdicts


def format_verdicts(verdicts: list[Verdict]) -> str:
    """One line per verdict, then ``verdict: PASS`` / ``verdict: FAIL (names)``."""
    lines = [v.line() for v in verdicts]
    failed = [v.name for v in verdicts if not v.passed]
    lines.append("verdict: PASS" if not failed else f"verdict: FAIL ({', '.join(failed)})")
    return "\n".join(lines)


def exit_code(reason: str, verdicts: list[Verdict]) -> int:
    """The exit status of a run that ended for ``reason`` with ``verdicts``.

    A supervisor stop is 3 unless the scenario expected exactly that stop
    (``stop_reason``): then the verdicts decide, as for a run that completed.
    """
    if reason == "interrupted":
        return EXIT_INTERRUPTED
    expected_stop = any(v.name == "stop_reason" and v.passed for v in verdicts)
    if reason == "supervisor" and not expected_stop:
        return EXIT_SUPERVISOR
    if reason in ("error", "killed"):  # killed: the run did not complete
        return EXIT_ERROR
    return EXIT_PASS if all(v.passed for v in verdicts) else EXIT_EXPECTATION
