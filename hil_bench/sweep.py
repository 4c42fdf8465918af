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
import hashlib
import itertools
import json
import math
import re
import shutil
import traceback
from collections.abc import Iterable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hil_bench.errors import ConfigError, LinkError
from hil_bench.executors import local_pool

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
    from hil_bench.telemetry.timing_report import timing_report

    scenario, path = load_scenario(scenario_name, [*overrides, "run.time_mode=lockstep"])
    result = run_scenario(scenario, out_dir, base_dir=path.parent, figures=False)
    summary = result.summary
    report = timing_report(
        result.columns,
        scenario.controller.period_s,
        result.counts,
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


RESULTS_FILENAME = "results.csv"
SWEEP_META_FILENAME = "sweep.json"
_RESULT_HEAD = ("point_id", "point", "status", "error")
_RETRIES = 3  # times a local pool whose worker died is rebuilt and its points resubmitted


def point_id(scenario: Any) -> str:
    """A point's identity: a hash of its fully resolved scenario and the hil-bench
    version (16 hex digits)."""
    from hil_bench import __version__

    text = json.dumps(scenario.model_dump(mode="json"), sort_keys=True)
    return hashlib.sha256(f"{__version__}\n{text}".encode()).hexdigest()[:16]


def safe_point(scenario_name: str, overrides: list[str], out_dir: str) -> dict[str, Any]:
    """:func:`run_point`, with an error recorded as the point's failure (its last
    traceback line and where it was raised) instead of raised."""
    folder = Path(out_dir)
    if folder.exists():  # an attempt on a worker that died: it never reported, run it again
        shutil.rmtree(folder)
    try:
        return {"status": "ok", "error": "", **run_point(scenario_name, overrides, out_dir)}
    except Exception as exc:  # a point that raises fails alone; the sweep goes on
        frames = traceback.extract_tb(exc.__traceback__)
        where = f" at {Path(frames[-1].filename).name}:{frames[-1].lineno}" if frames else ""
        message = str(exc).splitlines()[0] if str(exc) else ""
        return {"status": "failed", "error": f"{type(exc).__name__}: {message}{where}"}


def _parse_cell(text: str) -> Any:
    if text == "":
        return None
    if text in ("True", "False"):
        return text == "True"
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def read_results(out_dir: str | Path) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """A sweep folder's ``sweep.json`` and its results table (one row per finished
    point, in point order; numbers as numbers)."""
    out = Path(out_dir)
    meta_path, table_path = out / SWEEP_META_FILENAME, out / RESULTS_FILENAME
    if not meta_path.is_file() or not table_path.is_file():
        raise ConfigError(f"{out}: no {SWEEP_META_FILENAME} and {RESULTS_FILENAME}: not a sweep")
    meta = json.loads(meta_path.read_text(encoding="utf-8"))
    names = [a["name"] for a in meta["axes"]]
    with table_path.open(newline="", encoding="utf-8") as handle:
        rows = []
        for raw in csv.DictReader(handle):
            row: dict[str, Any] = {
                k: (v if k in names or k in ("point_id", "error", "status") else _parse_cell(v))
                for k, v in raw.items()
            }
            rows.append(row)
    latest = {row["point"]: row for row in rows}  # a rerun point's last row counts
    return meta, [latest[k] for k in sorted(latest)]


def run_sweep(
    scenario_name: str,
    axes: Sequence[Axis],
    out_dir: str | Path,
    *,
    overrides: Iterable[str] = (),
    executor: Executor | None = None,
    jobs: int | None = None,
    progress: bool = True,
    resume: bool = False,
) -> list[dict[str, Any]]:
    """Run the grid; write each finished point at once as a row of ``results.csv``
    (flushed), and at the end ``sweep.csv`` and ``sweep.png`` built from it; return the
    rows of the points that succeeded.

    Every point's scenario is resolved (and refused, if bad) before anything runs; a
    point is identified by :func:`point_id`. ``resume``: continue the sweep already in
    ``out_dir`` (the same scenario, axes and overrides), skipping the points its
    results table has as done. A point that raises is recorded as failed and the
    sweep goes on. A local pool whose worker dies is rebuilt and the unfinished points
    resubmitted. On Ctrl-C the points not yet started are cancelled, ``sweep.csv``
    holds the points done, and :class:`KeyboardInterrupt` propagates
    (``hil-bench sweep`` exits 130). An executor that drops its points (a Dask
    scheduler lost) raises :class:`LinkError` saying how many are done and how to
    resume; ``sweep.csv`` holds the points done.
    """
    from concurrent.futures import CancelledError, as_completed
    from concurrent.futures.process import BrokenProcessPool

    from tqdm import tqdm

    from hil_bench import __version__
    from hil_bench.scenarios import load_scenario

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    points = grid(axes)
    base = list(overrides)
    meta = {
        "scenario": scenario_name,
        "axes": [
            {"name": a.name, "fields": list(a.fields), "values": list(a.values)} for a in axes
        ],
        "overrides": base,
        "version": __version__,
    }
    point_overrides_list = [[*base, *point_overrides(axes, point)] for point in points]
    ids = [
        point_id(load_scenario(scenario_name, [*o, "run.time_mode=lockstep"])[0])
        for o in point_overrides_list
    ]  # (a bad point is refused here, before anything runs or is written)
    table_path = out / RESULTS_FILENAME
    done: set[int] = set()
    if resume:
        old_meta, old_rows = read_results(out)
        if {k: old_meta.get(k) for k in ("scenario", "axes", "overrides")} != {
            k: meta[k] for k in ("scenario", "axes", "overrides")
        }:
            raise ConfigError(
                f"--resume {out}: that sweep ran {old_meta.get('scenario')} over other axes "
                "or overrides; resume it with the same command"
            )
        done = {
            int(r["point"])
            for r in old_rows
            if r["status"] == "ok" and r["point_id"] == ids[int(r["point"])]
        }
    elif table_path.exists():
        raise ConfigError(f"{out} holds a sweep already: --resume it, or choose another --out")
    (out / SWEEP_META_FILENAME).write_text(json.dumps(meta, indent=2), encoding="utf-8")
    names = [a.name for a in axes]
    columns = [*_RESULT_HEAD, *names, *QUALITY_COLUMNS, "period_s", "out_dir"]
    new_table = not table_path.exists()
    handle = table_path.open("a", newline="", encoding="utf-8")
    writer = csv.DictWriter(handle, columns, extrasaction="ignore")
    if new_table:
        writer.writeheader()
        handle.flush()

    def record(i: int, result: dict[str, Any]) -> None:
        shown = {name: value.strip('"') for name, value in points[i].items()}
        row = {"point_id": ids[i], "point": i, **shown, **result}
        writer.writerow({k: "" if row.get(k) is None else row[k] for k in columns})
        handle.flush()
        done.add(i)

    own = executor is None
    bar = tqdm(total=len(points), initial=len(done), desc="sweep", unit="run",
               disable=not progress)  # fmt: skip
    interrupted = complete = lost = False
    try:
        for _attempt in range(_RETRIES + 1):
            pool: Executor = executor or local_pool(jobs)
            pending = [i for i in range(len(points)) if i not in done]
            futures = {
                pool.submit(
                    safe_point, scenario_name, point_overrides_list[i], str(out / f"point-{i:03d}")
                ): i
                for i in pending
            }
            try:
                for future in as_completed(futures):
                    record(futures[future], future.result())
                    bar.update(1)
                complete = True
            except BrokenProcessPool:  # (a dead worker's half-run point is redone)
                if not own:
                    raise
            except CancelledError:  # not by us: the executor dropped its work
                lost = True
                raise LinkError(
                    f"sweep: the executor dropped the points not done ({len(done)} of "
                    f"{len(points)} done, in {table_path}); --resume {out}"
                ) from None
            except KeyboardInterrupt:  # cancel the points not started; keep those done
                interrupted = True
                for future in futures:
                    finished = not future.cancel() and future.done()
                    if finished and future.exception() is None and futures[future] not in done:
                        record(futures[future], future.result())
                raise
            finally:
                if own:
                    pool.shutdown(wait=not interrupted, cancel_futures=interrupted)
            if complete:
                break
        else:
            raise ConfigError(f"sweep: the worker pool broke {_RETRIES + 1} times; --resume it")
    finally:
        bar.close()
        handle.close()
        if complete or interrupted or lost:
            report_sweep(out, plot=complete)
    return [r for r in read_results(out)[1] if r["status"] == "ok"]


def report_sweep(out_dir: str | Path, *, plot: bool = True) -> list[dict[str, Any]]:
    """``sweep.csv`` and ``sweep.png`` of a sweep folder, from its results table alone
    (``hil-bench sweep --report DIR``); returns the rows of the points that succeeded."""
    out = Path(out_dir)
    meta, rows = read_results(out)
    axes = [Axis(a["name"], tuple(a["fields"]), tuple(a["values"])) for a in meta["axes"]]
    ok = [r for r in rows if r["status"] == "ok"]
    _write_table(out / "sweep.csv", [a.name for a in axes], ok)
    if plot and ok:
        _plot(out / "sweep.png", axes, ok)
    return ok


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
    from hil_bench.telemetry.chart import Chart

    # a seed axis is not plotted along: each point shows the mean over its seeds, with
    # the min-max band
    seeds = [a for a in axes if a.fields == ("run.seed",)]
    shown = [a for a in axes if a not in seeds] or list(axes)
    seeds = [a for a in seeds if a not in shown]
    first = shown[0]
    second = shown[1] if len(shown) > 1 else None
    groups: dict[str, list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault(str(row[second.name]) if second else "", []).append(row)
    metrics = ("samples_to_threshold", "rms_error_px", "iae_px_s", "peak_control_mm_s")
    chart = Chart(4 * len(metrics), 3.4, dpi=90, tick_fontsize=9)
    cells = chart.grid(1, len(metrics), left=0.045, right=0.99, bottom=0.16, top=0.82,
                       wspace=0.28)  # fmt: skip
    panels = [chart.panel(*cell) for cell in cells[0]]
    duration_like = any(_WITH_UNIT.match(v.strip('"')) for v in first.values)
    for k, (label, group) in enumerate(groups.items()):
        color = f"C{k % 10}"
        by_x: dict[float, list[dict[str, Any]]] = {}
        for r in group:
            by_x.setdefault(axis_number(str(r[first.name]), r["period_s"]), []).append(r)
        xs = sorted(by_x)
        for panel, metric in zip(panels, metrics, strict=True):
            values = [
                [math.nan if r.get(metric) is None else float(r[metric]) for r in by_x[x]]
                for x in xs
            ]
            mean = [math.fsum(v) / len(v) for v in values]
            name = f"{second.name}={label}" if second else None
            panel.plot(xs, mean, marker="o", label=name, color=color, linewidth=1.5)
            if seeds:
                panel.fill_between(xs, [min(v) for v in values], [max(v) for v in values],
                                   color=color, alpha=0.2)  # fmt: skip
    for panel, metric in zip(panels, metrics, strict=True):
        panel.title(metric.replace("_", " "), fontsize=10)
        panel.xlabel(f"{first.name} (ms)" if duration_like else first.name, fontsize=9)
        panel.grid()
    if second:
        panels[0].legend(fontsize=8)
    over = f", mean and range over {len(seeds[0].values)} seeds" if seeds else ""
    chart.title(f"control quality against {first.name}{over} (unsettled runs: threshold n/a)",
                fontsize=11)  # fmt: skip
    chart.save(path)
