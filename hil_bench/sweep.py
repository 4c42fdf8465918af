"""Degradation sweeps: run a scenario over a grid of field values, in parallel.

``hil-bench sweep paper-static --vary latency=0,20,40,80ms`` runs one scenario per
grid point (the cartesian product of every ``--vary``), each in lockstep with its
own output folder, and writes ``sweep.csv`` (one row per point: the varied
values and the control quality: samples to threshold, settled or not, RMS and
final error, IAE, peak control, stale and lost counts) and a plot of quality
against the first varied field (one line per value of the second).

A field is any dotted scenario field (``controller.period_s``) or a short alias
(:data:`ALIASES`); a value list may end in a unit that applies to all its values
(``0,20,40ms``). Each point is a pure function of picklable arguments
(:func:`run_point`), and the runner takes any :class:`concurrent.futures.Executor`:
locally a process pool over the cores; for a large grid, a distributed engine's
executor (``docs/timing.md`` says how, with Dask or Ray).
"""

from __future__ import annotations

import csv
import itertools
import math
import os
import re
from collections.abc import Iterable, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hil_bench.errors import ConfigError

#: short names for the fields a sweep most often varies -> scenario fields
ALIASES: dict[str, tuple[str, ...]] = {
    "latency": ("faults.camera_latency",),
    "camera_latency": ("faults.camera_latency",),
    "command_latency": ("faults.command_latency",),
    "jitter": ("faults.camera_jitter",),
    "drop": ("faults.command_drop_rate",),
    "drop_rate": ("faults.command_drop_rate",),
    "frame_drop": ("faults.frame_drop_rate",),
    "period": ("controller.period_s",),
    "period_s": ("controller.period_s",),
    "noise": ("plant.noise.clip_px",),
    "j_hat": ("controller.x.j_hat_px_per_mm", "controller.y.j_hat_px_per_mm"),
    "seed": ("run.seed",),
}
_NUMBER = re.compile(r"^[0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?$")
_WITH_UNIT = re.compile(r"^([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*(ms|s|samples)$")
QUALITY_COLUMNS = (
    "samples_to_threshold",
    "settled",
    "samples_to_settle",
    "rms_error_px",
    "final_error_px",
    "mean_error_tail_px",
    "iae_px_s",
    "peak_control_mm_s",
    "stale_observations",
    "lost_commands",
    "e2e_latency_p50_ms",
)


@dataclass(frozen=True)
class Axis:
    """One varied field: its name as given, the scenario fields it sets, its values (TOML)."""

    name: str
    fields: tuple[str, ...]
    values: tuple[str, ...]


def parse_vary(text: str) -> Axis:
    """``"latency=0,20,40ms"`` -> an :class:`Axis` (values as TOML literals).

    A unit on the last value (``ms``, ``s``, ``samples``) applies to every bare number
    before it; values with a unit become TOML strings (``"20ms"``), others stay as given.
    """
    name, sep, values_text = text.partition("=")
    name = name.strip()
    raw = [v.strip() for v in values_text.split(",") if v.strip()]
    if not sep or not name or not raw:
        raise ConfigError(f"--vary {text!r}: expected FIELD=V1,V2,...")
    fields = ALIASES.get(name, (name,))
    last = _WITH_UNIT.match(raw[-1])
    unit = last.group(2) if last else ""
    values = []
    for value in raw:
        if unit and _NUMBER.match(value):
            value = f"{value}{unit}"
        values.append(f'"{value}"' if _WITH_UNIT.match(value) else value)
    return Axis(name, fields, tuple(values))


def grid(axes: Sequence[Axis]) -> list[dict[str, str]]:
    """Every point of the grid: ``{axis name: value}`` in row-major order."""
    names = [a.name for a in axes]
    return [
        dict(zip(names, combo, strict=True))
        for combo in itertools.product(*(a.values for a in axes))
    ]


def point_overrides(axes: Sequence[Axis], point: dict[str, str]) -> list[str]:
    """The ``field=value`` overrides of one grid point."""
    return [f"{field}={point[a.name]}" for a in axes for field in a.fields]


def run_point(scenario_name: str, overrides: list[str], out_dir: str) -> dict[str, Any]:
    """Run one grid point (in a worker process); return its quality row."""
    from hil_bench.runner import run_scenario
    from hil_bench.scenarios import load_scenario
    from hil_bench.telemetry import read_run_log
    from hil_bench.telemetry.timing_report import timing_report

    scenario, path = load_scenario(scenario_name, [*overrides, "run.time_mode=lockstep"])
    result = run_scenario(scenario, out_dir, base_dir=path.parent, figures=False)
    summary = result.summary
    report = timing_report(
        read_run_log(result.log_path), scenario.controller.period_s, result.counts
    )
    return {
        "samples_to_threshold": summary.samples_to_threshold,
        "settled": summary.samples_to_settle is not None,
        "samples_to_settle": summary.samples_to_settle,
        "rms_error_px": summary.rms_error_px,
        "final_error_px": summary.final_error_px,
        "mean_error_tail_px": summary.mean_error_tail_px,
        "iae_px_s": summary.iae_px_s,
        "peak_control_mm_s": summary.peak_control_mm_s,
        "stale_observations": result.counts.get("stale_observations"),
        "lost_commands": result.counts.get("lost_commands"),
        "e2e_latency_p50_ms": report.distributions["e2e_latency_ms"].p50,
        "period_s": scenario.controller.period_s,
        "out_dir": out_dir,
    }


def run_sweep(
    scenario_name: str,
    axes: Sequence[Axis],
    out_dir: str | Path,
    *,
    overrides: Iterable[str] = (),
    executor: Executor | None = None,
    jobs: int | None = None,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Run the grid; write ``sweep.csv`` and ``sweep.png`` in ``out_dir``; return the rows.

    On Ctrl-C the points not yet started are cancelled, ``sweep.csv`` holds the points
    done, and :class:`KeyboardInterrupt` propagates (``hil-bench sweep`` exits 130).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    points = grid(axes)
    base = list(overrides)
    own = executor is None
    pool: Executor = executor or ProcessPoolExecutor(max_workers=jobs or os.cpu_count() or 1)
    rows: list[dict[str, Any]] = [{} for _ in points]
    interrupted = complete = False
    futures: dict[Any, int] = {}

    def record(future: Any) -> None:
        i = futures[future]
        shown = {name: value.strip('"') for name, value in points[i].items()}
        rows[i] = {**shown, **future.result()}

    try:
        futures = {
            pool.submit(
                run_point,
                scenario_name,
                [*base, *point_overrides(axes, point)],
                str(out / f"point-{i:03d}"),
            ): i
            for i, point in enumerate(points)
        }
        from concurrent.futures import as_completed

        from tqdm import tqdm

        for future in tqdm(
            as_completed(futures),
            total=len(futures),
            desc="sweep",
            unit="run",
            disable=not progress,
        ):
            record(future)
        complete = True
    except KeyboardInterrupt:  # cancel the points not started; keep the table of those done
        interrupted = True
        for pending in futures:
            if not pending.cancel() and pending.done() and pending.exception() is None:
                record(pending)
        raise
    finally:
        if own:
            pool.shutdown(wait=not interrupted, cancel_futures=interrupted)
        if complete or interrupted:
            _write_table(out / "sweep.csv", [a.name for a in axes], [r for r in rows if r])
        if complete:
            _plot(out / "sweep.png", axes, rows)
    return rows


def _write_table(path: Path, names: list[str], rows: list[dict[str, Any]]) -> None:
    columns = [*names, *QUALITY_COLUMNS, "out_dir"]
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, columns, extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: "" if row.get(k) is None else row[k] for k in columns})


def axis_number(value: str, period_s: float) -> float:
    """A grid value as a number for plotting (durations in ms)."""
    text = str(value).strip('"')
    match = _WITH_UNIT.match(text)
    if match and match.group(2) == "ms":
        return float(match.group(1))
    if match and match.group(2) == "s":
        return float(match.group(1)) * 1e3
    if match and match.group(2) == "samples":
        return float(match.group(1)) * period_s * 1e3
    try:
        return float(text)
    except ValueError:
        return math.nan


def _plot(path: Path, axes: Sequence[Axis], rows: list[dict[str, Any]]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    first = axes[0]
    second = axes[1] if len(axes) > 1 else None
    groups: dict[str, list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault(row[second.name] if second else "", []).append(row)
    metrics = ("samples_to_threshold", "rms_error_px", "iae_px_s", "peak_control_mm_s")
    fig, panels = plt.subplots(1, len(metrics), figsize=(4 * len(metrics), 3.4))
    duration_like = any(_WITH_UNIT.match(v.strip('"')) for v in first.values)
    for label, group in groups.items():
        xs = [axis_number(r[first.name], r["period_s"]) for r in group]
        for ax, metric in zip(panels, metrics, strict=True):
            ys = [math.nan if r.get(metric) is None else float(r[metric]) for r in group]
            ax.plot(xs, ys, marker="o", label=f"{second.name}={label}" if second else None)
    for ax, metric in zip(panels, metrics, strict=True):
        ax.set_title(metric.replace("_", " "), fontsize=10)
        ax.set_xlabel(f"{first.name} (ms)" if duration_like else first.name)
        ax.grid(alpha=0.3)
    if second:
        panels[0].legend(fontsize=8)
    fig.suptitle("control quality against " + first.name + " (unsettled runs: threshold n/a)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
