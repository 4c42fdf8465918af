"""Telemetry: the per-sample run log, its JSON sidecar, summaries and figures.

* :mod:`~hil_bench.telemetry.runlog` -- :class:`RunLogWriter` (CSV, flushed per
  row, survives a kill) and :func:`read_run_log`; the standard
  :data:`RUN_LOG_COLUMNS`.
* :mod:`~hil_bench.telemetry.meta` -- :func:`write_run_meta` / :func:`read_run_meta`
  (``meta.json``) and :func:`collect_versions`.
* :mod:`~hil_bench.telemetry.summary` -- :func:`summarize_run` ->
  :class:`RunSummary`, :func:`format_summary`, :func:`summary_to_dict`.
* :mod:`~hil_bench.telemetry.figures` -- :func:`write_figures` (the paper's
  Figs. 2-8 as PNG, drawn by :mod:`~hil_bench.telemetry.chart` on Pillow). Imported
  lazily, so the loop never pays for them.

Column units and the summary's definitions: ``docs/telemetry.md``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from hil_bench.telemetry.meta import (
    META_FILENAME,
    collect_versions,
    read_run_meta,
    write_run_meta,
)
from hil_bench.telemetry.runlog import (
    RUN_LOG_COLUMNS,
    RUN_LOG_FILENAME,
    Cell,
    RunLogWriter,
    read_run_log,
)
from hil_bench.telemetry.summary import (
    SUMMARY_COLUMNS,
    RunSummary,
    format_summary,
    summarize_run,
    summary_to_dict,
)

if TYPE_CHECKING:
    from hil_bench.telemetry.figures import FIGURE_KINDS, FigureKind, write_figures

__all__ = [
    "FIGURE_KINDS",
    "META_FILENAME",
    "RUN_LOG_COLUMNS",
    "RUN_LOG_FILENAME",
    "SUMMARY_COLUMNS",
    "Cell",
    "FigureKind",
    "RunLogWriter",
    "RunSummary",
    "collect_versions",
    "format_summary",
    "read_run_log",
    "read_run_meta",
    "summarize_run",
    "summary_to_dict",
    "write_figures",
    "write_run_meta",
]

_LAZY = frozenset({"FIGURE_KINDS", "FigureKind", "write_figures"})


def __getattr__(name: str) -> Any:
    """Import :mod:`hil_bench.telemetry.figures` (and Pillow) on first use."""
    if name in _LAZY:
        from hil_bench.telemetry import figures

        return getattr(figures, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
