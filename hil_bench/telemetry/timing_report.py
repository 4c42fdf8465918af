"""The timing report of a run: latencies, periods, stage times, stale and lost data.

Made from a run log (``run.csv``) and the run's counts (``meta.json``: what the
fault wrapper injected, stale observations, lost commands). Percentiles are
numpy's linear interpolation over the finite values; histograms use fixed bins
stated in the JSON. Quantities (``docs/timing.md``):

* ``e2e_latency`` — photons to motion: plant time at which a command was first
  applied minus the capture time of the frame it was computed from; also in
  samples (divided by the sampling period);
* ``command_latency`` — the driver's own command-to-application measurement
  (``latency_s``), where the driver reports one;
* ``period`` and ``period_error`` — the loop's actual period and its error against
  the deadline (real time only; lockstep has no deadlines);
* ``stage.acquire|detect|control|send`` — stage durations per tick;
* counts — overruns, stale observations, lost commands, and each injected fault.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

import numpy as np

from hil_bench.types import FloatArray

TIMING_FILENAME = "timing.json"
TIMING_PLOT_FILENAME = "timing_report.png"
_HISTOGRAM_BINS = 20


@dataclass(frozen=True)
class Distribution:
    """p50/p95/p99/max (and count, mean) of one timing quantity, with a histogram."""

    unit: str
    count: int
    mean: float | None
    p50: float | None
    p95: float | None
    p99: float | None
    max: float | None
    histogram_edges: list[float] = field(default_factory=list)
    histogram_counts: list[int] = field(default_factory=list)

    @classmethod
    def of(cls, values: FloatArray, unit: str, scale: float = 1.0) -> Distribution:
        """The distribution of the finite ``values`` times ``scale`` (e.g. 1e3 for ms)."""
        finite = values[np.isfinite(values)] * scale
        if finite.size == 0:
            return cls(unit, 0, None, None, None, None, None)
        p50, p95, p99 = (float(v) for v in np.percentile(finite, [50, 95, 99]))
        low, high = float(np.min(finite)), float(np.max(finite))
        if high - low <= 1e-9 * max(1.0, abs(high)):  # one value (up to rounding)
            low, high = low - 0.5, high + 0.5
        counts, edges = np.histogram(finite, bins=_HISTOGRAM_BINS, range=(low, high))
        return cls(
            unit,
            int(finite.size),
            float(np.mean(finite)),
            p50,
            p95,
            p99,
            float(np.max(finite)),
            [float(e) for e in edges],
            [int(c) for c in counts],
        )

    def line(self, name: str) -> str:
        """One line of text: ``name  p50 / p95 / p99 / max unit (n)``."""
        if self.count == 0:
            return f"{name:22s} n/a"
        return (
            f"{name:22s} p50 {self.p50:9.3f}  p95 {self.p95:9.3f}  p99 {self.p99:9.3f}  "
            f"max {self.max:9.3f} {self.unit}  (n={self.count})"
        )


@dataclass(frozen=True)
class TimingReport:
    """Everything the timing report says about one run."""

    period_s: float
    distributions: dict[str, Distribution]
    counts: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {
            "period_s": self.period_s,
            "distributions": {k: vars(v) for k, v in self.distributions.items()},
            "counts": self.counts,
        }


#: the run-log columns :func:`timing_report` reads (``read_run_log(path, columns)``)
TIMING_REPORT_COLUMNS: Final = frozenset(
    {
        "sample", "e2e_latency_s", "latency_s", "period_s", "period_error_s",
        "t_acquire_s", "t_detect_s", "t_control_s", "t_send_s",
        "frame_age_s", "overrun", "stale", "capture_s", "lost_commands",
    }
)  # fmt: skip


def _col(columns: Mapping[str, Any], name: str) -> FloatArray:
    if name not in columns:
        return np.array([], dtype=np.float64)
    return np.asarray(columns[name], dtype=np.float64)


def timing_report(
    columns: Mapping[str, Any], period_s: float, counts: Mapping[str, Any] | None = None
) -> TimingReport:
    """Build the report from run-log columns, the sampling period and the run's counts."""
    e2e = _col(columns, "e2e_latency_s")
    dists = {
        "e2e_latency_ms": Distribution.of(e2e, "ms", 1e3),
        "e2e_latency_samples": Distribution.of(e2e / period_s, "samples"),
        "command_latency_ms": Distribution.of(_col(columns, "latency_s"), "ms", 1e3),
        "period_ms": Distribution.of(_col(columns, "period_s"), "ms", 1e3),
        "period_error_us": Distribution.of(np.abs(_col(columns, "period_error_s")), "us", 1e6),
    }
    for stage in ("acquire", "detect", "control", "send"):
        dists[f"stage_{stage}_us"] = Distribution.of(_col(columns, f"t_{stage}_s"), "us", 1e6)
    dists["frame_age_ms"] = Distribution.of(_col(columns, "frame_age_s"), "ms", 1e3)
    overrun = _col(columns, "overrun")
    stale = _col(columns, "stale")
    all_counts: dict[str, Any] = {
        "samples": int(_col(columns, "sample").size),
        "overruns": int(np.nansum(overrun)) if overrun.size else 0,
        "stale_ticks_logged": int(np.nansum(stale)) if stale.size else 0,
        "e2e_latencies_measured": int(np.isfinite(e2e).sum()),
    }
    all_counts.update(_camera_counts(_col(columns, "capture_s")))
    lost = _col(columns, "lost_commands")
    finite_lost = lost[np.isfinite(lost)]
    all_counts["lost_commands_logged"] = int(finite_lost[-1]) if finite_lost.size else 0
    all_counts.update(dict(counts or {}))
    return TimingReport(period_s, dists, all_counts)


def _camera_counts(capture_s: FloatArray) -> dict[str, Any]:
    """The frames the ticks used: how many, at what rate they came (plant time), and
    how many ticks used the same frame as the tick before."""
    finite = capture_s[np.isfinite(capture_s)]
    if finite.size == 0:
        return {}
    frames = int(np.unique(finite).size)
    span_s = float(finite.max() - finite.min())
    return {
        "frames_used": frames,
        "frame_rate_hz": (frames - 1) / span_s if span_s > 0.0 else None,
        "ticks_reusing_a_frame": int(np.count_nonzero(np.diff(capture_s) == 0.0)),
    }


def format_timing_report(report: TimingReport) -> str:
    """The report as text for the terminal."""
    lines = [f"timing report (sampling period {report.period_s * 1e3:g} ms)"]
    for name, dist in report.distributions.items():
        lines.append("  " + dist.line(name))
    counts = report.counts
    simple = {k: v for k, v in counts.items() if not isinstance(v, dict)}
    lines.append("  counts: " + ", ".join(f"{k} {v}" for k, v in simple.items()))
    injected = counts.get("injected")
    if isinstance(injected, dict):
        nonzero = {k: v for k, v in injected.items() if v}
        lines.append(
            "  injected: "
            + (
                ", ".join(f"{k} {v}" for k, v in nonzero.items())
                or "no drops, duplicates, reorders, freezes or bursts"
            )
        )
    if "frames_used" in counts:
        lines.append("  " + _camera_line(counts, report.distributions["frame_age_ms"]))
    waits = counts.get("waits")
    if isinstance(waits, dict):
        lines.append("  " + _waits_line(waits))
    return "\n".join(lines)


def _camera_line(counts: Mapping[str, Any], age: Distribution) -> str:
    rate = counts["frame_rate_hz"]
    rate_text = "n/a" if rate is None else f"{rate:.1f} Hz"
    age_text = "n/a" if age.count == 0 else f"p50 {age.p50:.2f} / p99 {age.p99:.2f} ms"
    return (
        f"camera: {counts['frames_used']} frames used at {rate_text} (plant time); "
        f"{counts['ticks_reusing_a_frame']} of {counts['samples']} ticks reused the "
        f"previous tick's frame; frame age at use {age_text}"
    )


def _waits_line(waits: Mapping[str, Any]) -> str:
    """The real-time clock's waits in one line (:class:`hil_bench.clock.WaitStats`)."""

    def us(name: str) -> str:
        value = waits.get(name)
        return "n/a" if value is None or not math.isfinite(value) else f"{value * 1e6:.0f}"

    return (
        f"waits: spin margin {waits['margin_s'] * 1e3:.2f} ms at the end; the last 1024 sleeps "
        f"woke p50 {us('overshoot_p50_s')} / p99 {us('overshoot_p99_s')} / max "
        f"{us('overshoot_max_s')} us late; {waits['late_wakes']} of {waits['sleeps']} woke "
        f"past the deadline; spun {waits['spin_s']:.2f} s in all"
    )


def write_timing_report(report: TimingReport, out_dir: str | Path, plot: bool = True) -> list[Path]:
    """Write ``timing.json`` (and ``timing_report.png``) into ``out_dir``; return the paths."""
    out = Path(out_dir)
    path = out / TIMING_FILENAME
    path.write_text(json.dumps(report.to_dict(), indent=2, allow_nan=False, default=_json_default))
    written = [path]
    if plot:
        written.append(_plot(report, out / TIMING_PLOT_FILENAME))
    return written


def _json_default(value: object) -> object:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    raise TypeError(f"not JSON serialisable: {value!r}")


def _plot(report: TimingReport, path: Path) -> Path:
    from hil_bench.telemetry.chart import Chart

    names = [
        n
        for n in (
            "e2e_latency_ms",
            "command_latency_ms",
            "period_error_us",
            "stage_acquire_us",
            "stage_detect_us",
            "stage_control_us",
        )
        if report.distributions[n].count
    ]
    cols = 3
    rows = max(1, math.ceil(len(names) / cols))
    height_in = 3.2 * rows
    chart = Chart(12, height_in, dpi=90, tick_fontsize=9)
    # fixed margins, 0.6 in above and below
    cells = chart.grid(rows, cols, left=0.06, right=0.98, bottom=0.6 / height_in,
                       top=1.0 - 0.6 / height_in, hspace=0.6, wspace=0.25)  # fmt: skip
    for cell, name in zip([c for row in cells for c in row], names, strict=False):
        panel = chart.panel(*cell)
        dist = report.distributions[name]
        panel.stairs(dist.histogram_counts, np.asarray(dist.histogram_edges), alpha=0.6)
        for label, value in (("p50", dist.p50), ("p99", dist.p99)):
            if value is not None:
                panel.axvline(value, linestyle="--", linewidth=1)
                panel.text(value, 0.9, f" {label}", y_in="axes", fontsize=8)
        panel.title(name.replace("_", " "), fontsize=10)
        panel.xlabel(dist.unit, fontsize=9)
        panel.ylabel("samples", fontsize=9)
    chart.title(f"timing report, h = {report.period_s * 1e3:g} ms", fontsize=11)
    return chart.save(path)
