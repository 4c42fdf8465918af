"""A run's summary numbers, computed from its log columns.

:func:`summarize_run` takes the columns of a run log (as
:func:`~hil_bench.telemetry.runlog.read_run_log` returns them, or arrays the
loop kept) and returns a :class:`RunSummary`. Every field that needs a column
the run did not log (or logged blank) is ``None``.

Definitions (also in ``docs/telemetry.md``):

* *error* -- ``true_error_px`` where that column has any finite value (a
  simulation), else ``error_px`` (the measured error); ``error_source`` says which.
* *inside the threshold* -- ``error < threshold_px`` (strictly, as the paper's
  "smaller than the prescribed threshold").
* *the approach* -- the rows with ``sample >= 0``: a run that probes for its control
  directions first logs the probe's ticks as negative samples (and times), and the
  threshold, settle, final-error, RMS and IAE figures are of the approach alone.
* ``samples_to_threshold`` -- the ``sample`` number of the first sample inside
  the threshold (first entry; the paper's stop rule).
  ``samples_to_settle`` -- the first sample from which the error stays inside
  the threshold to the end of the run.
* *tail window* -- samples of the approach with ``t_s >= t_last - tail_s``.
* *steady window* -- samples with ``t_s >= steady_from_s`` (default: the tail
  window); the per-axis RMS there is of ``ref - hand`` from the true positions
  where both are logged, else the measured ones.
* ``iae_px_s`` -- trapezoidal integral of ``|error|`` over ``t_s``.
* period and period-error statistics are over the samples that logged them;
  the period error is taken as ``|period_error_s|``; all in microseconds.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, Final, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hil_bench.errors import ConfigError
from hil_bench.types import FloatArray

__all__ = ["SUMMARY_COLUMNS", "RunSummary", "format_summary", "summarize_run", "summary_to_dict"]

Columns = Mapping[str, ArrayLike]

_STAGES = ("acquire", "detect", "control", "send")

#: the run-log columns :func:`summarize_run` reads (``read_run_log(path, columns)``)
SUMMARY_COLUMNS: Final = frozenset(
    {
        "sample", "t_s", "error_px", "true_error_px",
        "hand_x_px", "hand_y_px", "ref_x_px", "ref_y_px",
        "true_hand_x_px", "true_hand_y_px", "true_ref_x_px", "true_ref_y_px",
        "u_x_mm_s", "u_y_mm_s", "cmd_vx_mm_s", "cmd_vy_mm_s", "cmd_vz_mm_s",
        "period_s", "period_error_s", "overrun",
        "t_acquire_s", "t_detect_s", "t_control_s", "t_send_s", "latency_s",
    }
)  # fmt: skip


@dataclasses.dataclass(frozen=True)
class RunSummary:
    """Summary numbers of one run; units in the names; ``None`` = not logged."""

    samples: int
    probe_samples: int
    duration_s: float | None
    error_source: Literal["true", "measured", "none"]
    threshold_px: float
    samples_to_threshold: int | None
    time_to_threshold_s: float | None
    samples_to_settle: int | None
    final_error_px: float | None
    rms_error_px: float | None
    tail_s: float
    rms_error_tail_px: float | None
    mean_error_tail_px: float | None
    steady_from_s: float | None
    steady_rms_x_px: float | None
    steady_rms_y_px: float | None
    iae_px_s: float | None
    peak_control_mm_s: float | None
    peak_command_speed_mm_s: float | None
    period_p50_us: float | None
    period_p99_us: float | None
    period_max_us: float | None
    period_error_p50_us: float | None
    period_error_p99_us: float | None
    period_error_max_us: float | None
    overruns: int | None
    stage_p99_us: dict[str, float | None]
    latency_p50_us: float | None
    measured_final_error_px: float | None = None
    """The measured error (``error_px``, what the controller saw) of the last sample,
    px: the like-for-like figure between a simulation and a driver without truth."""
    measured_rms_error_tail_px: float | None = None


def _column(columns: Columns, name: str, n: int) -> FloatArray | None:
    """Column ``name`` as float64 of length n, or None if absent or all NaN."""
    if name not in columns:
        return None
    array = np.asarray(columns[name], dtype=np.float64).reshape(-1)
    if array.shape[0] != n:
        raise ConfigError(f"column {name!r}: {array.shape[0]} samples, expected {n}")
    if not np.isfinite(array).any():
        return None
    return array


def _n_samples(columns: Columns) -> int:
    lengths = {np.asarray(v).reshape(-1).shape[0] for v in columns.values()}
    if len(lengths) > 1:
        raise ConfigError(f"run log columns: unequal lengths {sorted(lengths)}")
    return lengths.pop() if lengths else 0


def _finite(values: FloatArray | None) -> FloatArray | None:
    if values is None:
        return None
    kept = values[np.isfinite(values)]
    return kept if kept.size else None


def _rms(values: FloatArray | None) -> float | None:
    kept = _finite(values)
    return None if kept is None else float(np.sqrt(np.mean(kept * kept)))


def _stat_mean(values: FloatArray | None) -> float | None:
    kept = _finite(values)
    return None if kept is None else float(np.mean(kept))


def _stat(values: FloatArray | None, what: str, scale: float = 1.0) -> float | None:
    kept = _finite(values)
    if kept is None:
        return None
    if what == "max":
        return float(np.max(kept)) * scale
    return float(np.percentile(kept, float(what))) * scale


def _pair_error(columns: Columns, n: int, axis: str, true: bool) -> FloatArray | None:
    prefix = "true_" if true else ""
    ref = _column(columns, f"{prefix}ref_{axis}_px", n)
    hand = _column(columns, f"{prefix}hand_{axis}_px", n)
    return None if ref is None or hand is None else ref - hand


def summarize_run(
    columns: Columns,
    *,
    threshold_px: float,
    tail_s: float = 2.0,
    steady_from_s: float | None = None,
) -> RunSummary:
    """Summarize a run from its log columns.

    Parameters
    ----------
    columns : ``{name: array of shape (n,)}``, the run log's columns
        (see ``RUN_LOG_COLUMNS``); any may be missing. All arrays have length n.
    threshold_px : float > 0, the pixel threshold of the stop condition.
    tail_s : float > 0, the length of the tail window for the tail RMS and mean.
    steady_from_s : start of the steady window (run time, s) for the per-axis
        RMS tracking errors; ``None``: the tail window.
    """
    if not threshold_px > 0:
        raise ConfigError(f"threshold_px = {threshold_px!r}: must be > 0")
    if not tail_s > 0:
        raise ConfigError(f"tail_s = {tail_s!r}: must be > 0")
    n = _n_samples(columns)
    sample = _column(columns, "sample", n)
    sample_numbers = sample if sample is not None else np.arange(n, dtype=np.float64)
    t_s = _column(columns, "t_s", n)

    error = _column(columns, "true_error_px", n)
    source: Literal["true", "measured", "none"] = "true"
    if error is None:
        error, source = _column(columns, "error_px", n), "measured"
    if error is None:
        source = "none"

    measured = _column(columns, "error_px", n)
    to_threshold = time_to_threshold = to_settle = final = None
    iae = None
    approach = sample_numbers >= 0  # the probe's rows, before the approach, are negative
    tail_mask: NDArray[np.bool_] = approach.copy()
    if t_s is not None:
        tail_mask &= t_s >= np.nanmax(t_s) - tail_s
    approach_error = None if error is None else error[approach]
    if approach_error is not None and approach_error.size:
        approach_samples = sample_numbers[approach]
        approach_t_s = None if t_s is None else t_s[approach]
        inside = approach_error < threshold_px  # NaN compares False: not inside
        if inside.any():
            first = int(np.argmax(inside))
            to_threshold = int(approach_samples[first])
            time_to_threshold = float(approach_t_s[first]) if approach_t_s is not None else None
        if inside[-1]:
            outside = np.flatnonzero(~inside)
            settle = int(outside[-1]) + 1 if outside.size else 0
            to_settle = int(approach_samples[settle])
        final = float(approach_error[-1]) if math.isfinite(approach_error[-1]) else None
        if approach_t_s is not None and approach_error.size >= 2:
            abs_e = np.abs(approach_error)
            terms = 0.5 * (abs_e[1:] + abs_e[:-1]) * np.diff(approach_t_s)
            iae = float(np.sum(terms[np.isfinite(terms)]))

    steady_mask = tail_mask
    if steady_from_s is not None and t_s is not None:
        steady_mask = approach & (t_s >= steady_from_s)
    steady = {}
    for axis in ("x", "y"):
        axis_error = _pair_error(columns, n, axis, True)
        if axis_error is None:
            axis_error = _pair_error(columns, n, axis, False)
        steady[axis] = None if axis_error is None else _rms(axis_error[steady_mask])

    u = [
        c
        for c in (_column(columns, "u_x_mm_s", n), _column(columns, "u_y_mm_s", n))
        if c is not None
    ]
    peak_u = _stat(np.abs(np.concatenate([c[approach] for c in u])), "max") if u else None
    cmd = [_column(columns, f"cmd_v{a}_mm_s", n) for a in "xyz"]
    cmd_parts = [np.nan_to_num(c[approach]) for c in cmd if c is not None]
    peak_cmd = _stat(np.sqrt(sum(c * c for c in cmd_parts)), "max") if cmd_parts else None

    period = _column(columns, "period_s", n)
    period_error = _column(columns, "period_error_s", n)
    abs_period_error = None if period_error is None else np.abs(period_error)
    overrun = _column(columns, "overrun", n)
    duration = None
    if t_s is not None:
        duration = float(np.nanmax(t_s) - np.nanmin(t_s))
    return RunSummary(
        samples=n,
        probe_samples=int(np.count_nonzero(~approach)),
        duration_s=duration,
        error_source=source,
        threshold_px=float(threshold_px),
        samples_to_threshold=to_threshold,
        time_to_threshold_s=time_to_threshold,
        samples_to_settle=to_settle,
        final_error_px=final,
        rms_error_px=_rms(approach_error),
        tail_s=float(tail_s),
        rms_error_tail_px=None if error is None else _rms(error[tail_mask]),
        mean_error_tail_px=_stat_mean(None if error is None else error[tail_mask]),
        steady_from_s=steady_from_s,
        steady_rms_x_px=steady["x"],
        steady_rms_y_px=steady["y"],
        iae_px_s=iae,
        peak_control_mm_s=peak_u,
        peak_command_speed_mm_s=peak_cmd,
        period_p50_us=_stat(period, "50", 1e6),
        period_p99_us=_stat(period, "99", 1e6),
        period_max_us=_stat(period, "max", 1e6),
        period_error_p50_us=_stat(abs_period_error, "50", 1e6),
        period_error_p99_us=_stat(abs_period_error, "99", 1e6),
        period_error_max_us=_stat(abs_period_error, "max", 1e6),
        overruns=None if overrun is None else int(np.nansum(overrun)),
        stage_p99_us={s: _stat(_column(columns, f"t_{s}_s", n), "99", 1e6) for s in _STAGES},
        latency_p50_us=_stat(_column(columns, "latency_s", n), "50", 1e6),
        measured_final_error_px=_last_finite(measured),
        measured_rms_error_tail_px=None if measured is None else _rms(measured[tail_mask]),
    )


def _last_finite(values: FloatArray | None) -> float | None:
    if values is None or values.size == 0 or not math.isfinite(values[-1]):
        return None
    return float(values[-1])


def summary_to_dict(summary: RunSummary) -> dict[str, Any]:
    """The summary as a JSON-ready dict (non-finite floats become ``None``)."""

    def clean(value: Any) -> Any:
        if isinstance(value, float) and not math.isfinite(value):
            return None
        if isinstance(value, dict):
            return {k: clean(v) for k, v in value.items()}
        return value

    return {k: clean(v) for k, v in dataclasses.asdict(summary).items()}


def _fmt(value: float | int | None, unit: str = "", digits: int = 2) -> str:
    if value is None:
        return "n/a"
    text = str(value) if isinstance(value, int) else f"{value:.{digits}f}"
    return f"{text} {unit}".rstrip()


def format_summary(summary: RunSummary) -> str:
    """A short human-readable summary (a few lines, no trailing newline)."""
    s = summary
    src = s.error_source  # every error line says where its numbers come from
    lines = [
        f"samples {s.samples}"
        + (f" ({s.probe_samples} of them the probe's, before sample 0)" if s.probe_samples else "")
        + f", duration {_fmt(s.duration_s, 's', 3)}, error from {src} positions",
        f"samples to threshold ({s.threshold_px:g} px, first entry, {src}) "
        f"{_fmt(s.samples_to_threshold)}; settled from sample {_fmt(s.samples_to_settle)}",
        f"error ({src}): final {_fmt(s.final_error_px, 'px')}, RMS {_fmt(s.rms_error_px, 'px')}, "
        f"last {s.tail_s:g} s: RMS {_fmt(s.rms_error_tail_px, 'px')}, "
        f"mean {_fmt(s.mean_error_tail_px, 'px')}; IAE {_fmt(s.iae_px_s, 'px*s')}",
    ]
    if src == "true":  # the like-for-like line for a driver that has no truth
        lines.append(
            f"error (measured, as the controller saw it): final "
            f"{_fmt(s.measured_final_error_px, 'px')}, last {s.tail_s:g} s: RMS "
            f"{_fmt(s.measured_rms_error_tail_px, 'px')}"
        )
    lines += [
        f"steady RMS tracking error ({src}): x {_fmt(s.steady_rms_x_px, 'px')}, "
        f"y {_fmt(s.steady_rms_y_px, 'px')}",
        f"peak |u| {_fmt(s.peak_control_mm_s, 'mm/s', 1)}, "
        f"peak |command| {_fmt(s.peak_command_speed_mm_s, 'mm/s', 1)}",
        f"loop period p50/p99/max {_fmt(s.period_p50_us, digits=0)}/"
        f"{_fmt(s.period_p99_us, digits=0)}/{_fmt(s.period_max_us, 'us', 0)}; "
        f"|period error| p50/p99/max {_fmt(s.period_error_p50_us, digits=0)}/"
        f"{_fmt(s.period_error_p99_us, digits=0)}/{_fmt(s.period_error_max_us, 'us', 0)}; "
        f"overruns {_fmt(s.overruns)}",
    ]
    return "\n".join(lines)
