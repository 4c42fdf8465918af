"""A run's result, and the last step of every run: summary, verdicts, meta.json, figures."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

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
from hil_bench.telemetry.verdicts import VERDICT_COLUMNS, Verdict, exit_code, judge

__all__ = ["RunResult", "finish_run"]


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
) -> RunResult:
    """Summarize, judge and draw a run from its log; complete and write ``meta.json``.

    Used at the end of every run and by ``hil-bench summarize`` for a run that was
    killed (its log and ``meta.json`` are there; the summary, verdicts and figures
    are not).
    """
    figure_columns: frozenset[str] = frozenset()
    if figures:
        from hil_bench.telemetry.figures import FIGURE_COLUMNS

        figure_columns = FIGURE_COLUMNS
    # (the rest of a 60-column log is not kept; what only the summary and the verdicts
    # read is dropped before the figures are drawn)
    columns = read_run_log(log_path, SUMMARY_COLUMNS | VERDICT_COLUMNS | figure_columns)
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
    columns = {name: values for name, values in columns.items() if name in figure_columns}
    if figures and len(columns.get("sample", ())) > 1:
        from hil_bench.telemetry.figures import write_figures

        written = write_figures(columns, out, scenario.run.figures)
        probe = meta.get("probe")
        if probe and probe.get("finished"):
            from hil_bench.telemetry.figures import write_probe_figure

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
        camera_mode=str(meta.get("camera_mode", "")),
    )
