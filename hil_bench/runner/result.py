"""A run's result, and the last step of every run: summary, verdicts, meta.json, figures."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray

from hil_bench.runtime.loop import LoopResult, RunStopped
from hil_bench.scenarios.schema import Scenario
from hil_bench.telemetry import (
    SUMMARY_COLUMNS,
    RunSummary,
    read_run_log,
    summarize_run,
    summary_to_dict,
    write_run_meta,
)
from hil_bench.telemetry.timing_report import TIMING_REPORT_COLUMNS
from hil_bench.telemetry.verdicts import VERDICT_COLUMNS, Verdict, exit_code, judge

__all__ = ["RUN_END_COLUMNS", "RunResult", "finish_run", "run_end_columns"]

RUN_END_COLUMNS: Final = SUMMARY_COLUMNS | VERDICT_COLUMNS | TIMING_REPORT_COLUMNS
"""The log columns a run's end reads, figures aside: the summary's, the verdicts' and
the timing report's (``hil-bench timing``, a sweep's points)."""


def run_end_columns(figures: bool) -> frozenset[str]:
    """:data:`RUN_END_COLUMNS`, and the figures' columns if they are drawn."""
    if not figures:
        return RUN_END_COLUMNS
    from hil_bench.telemetry.figures import FIGURE_COLUMNS

    return RUN_END_COLUMNS | FIGURE_COLUMNS


@dataclass
class RunResult:
    """What a run produced."""

    summary: RunSummary
    out_dir: Path
    log_path: Path
    reason: str
    wall_s: float
    figures: list[Path] = field(default_factory=list)
    loop: LoopResult | None = None
    counts: dict[str, Any] = field(default_factory=dict)
    stop: RunStopped | None = None
    """What the supervisor stopped the run for (reason ``supervisor``), else None."""
    verdicts: list[Verdict] = field(default_factory=list)
    """One per criterion of the scenario's ``[expect]`` table."""
    exit_code: int = 0
    """The run's exit status (docs/verdicts.md): 0 pass, 1 expectation failed, 3 stopped by
    the supervisor, 130 interrupted."""
    columns: Mapping[str, NDArray[np.generic]] = field(default_factory=dict)
    """The log columns the run's end read (:func:`run_end_columns`), ``(n_rows,)`` each:
    kept as the loop wrote them (float64; the columns only the figures read float32),
    or read back from ``run.csv`` (float64, int64 for an all-integer column)."""
    camera_mode: str = ""
    """Where the observations came from (meta.json's ``camera_mode``): "analytic
    projection", "in-process render", "frames over TCP", "video capture" or "features
    (smart camera)"."""


def finish_run(
    out: Path,
    log_path: Path,
    scenario: Scenario,
    meta: dict[str, Any],
    reason: str,
    wall_s: float,
    figures: bool,
    kept: Mapping[str, NDArray[np.generic]] | None = None,
) -> RunResult:
    """Summarize, judge and draw a run from its log; complete and write ``meta.json``.

    Used at the end of every run and by ``hil-bench summarize`` for a run that was
    killed (its log and ``meta.json`` are there; the summary, verdicts and figures
    are not). ``kept``: the columns of :func:`run_end_columns` as the loop wrote them
    (:class:`~hil_bench.telemetry.kept_columns.KeptColumns`); without it they are read
    back from the log (the other columns' cells are not converted).
    """
    columns = kept if kept is not None else read_run_log(log_path, run_end_columns(figures))
    summary = summarize_run(
        columns, threshold_px=scenario.run.threshold_px, tail_s=scenario.run.tail_s
    )
    stopped = meta.get("supervisor", {}).get("reason") if reason == "supervisor" else None
    verdicts = judge(
        scenario.expect.model_dump(), summary, columns, meta.get("counts", {}), stopped
    )
    code = exit_code(reason, verdicts)
    meta.update(
        {
            "stop_reason": reason,
            "wall_s": wall_s,
            "summary": summary_to_dict(summary),
            "verdicts": [dataclasses.asdict(v) for v in verdicts],
            "exit_code": code,
        }
    )
    write_run_meta(out, meta)
    written: list[Path] = []
    if figures and len(columns.get("sample", ())) > 1:
        from hil_bench.telemetry.figures import write_figures, write_probe_figure

        written = write_figures(columns, out, scenario.run.figures)
        probe = meta.get("probe")
        if probe and probe.get("finished"):
            written.append(write_probe_figure(columns, probe, out))
    return RunResult(
        summary,
        out,
        log_path,
        reason,
        wall_s,
        written,
        verdicts=verdicts,
        exit_code=code,
        columns=columns,
        camera_mode=str(meta.get("camera_mode", "")),
    )
