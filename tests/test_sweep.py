"""Degradation sweeps: --vary parsing, the grid, and a tiny sweep run in this process."""

from __future__ import annotations

import csv
import math
from collections.abc import Callable
from concurrent.futures import Executor, Future
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import pytest

from hil_bench.errors import ConfigError
from hil_bench.sweep import (
    QUALITY_COLUMNS,
    Axis,
    axis_number,
    grid,
    parse_vary,
    point_overrides,
    run_sweep,
)
from hil_bench.telemetry import read_run_log, read_run_meta

T = TypeVar("T")
SHORT = ("run.duration_s=0.4",)  # 20 samples at h = 20 ms


class InlineExecutor(Executor):
    """Runs each task at once in this process; records whether it was shut down."""

    def __init__(self) -> None:
        self.calls: list[tuple[Any, ...]] = []
        self.was_shut_down = False

    def submit(self, fn: Callable[..., T], /, *args: Any, **kwargs: Any) -> Future[T]:
        self.calls.append(args)
        future: Future[T] = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:
            future.set_exception(exc)
        return future

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self.was_shut_down = True


def _quality(row: dict[str, Any]) -> dict[str, Any]:
    return {k: row[k] for k in QUALITY_COLUMNS}


# --- parse_vary -------------------------------------------------------------------


def test_a_unit_on_the_last_value_applies_to_every_bare_number() -> None:
    assert parse_vary("latency=0,20,40ms") == Axis(
        "latency", ("faults.camera_latency",), ('"0ms"', '"20ms"', '"40ms"')
    )


@pytest.mark.parametrize(
    ("text", "values"),
    [
        ("jitter=0,0.02s", ('"0s"', '"0.02s"')),
        ("jitter=1,2samples", ('"1samples"', '"2samples"')),
        ("jitter=20ms,3", ('"20ms"', "3")),  # a unit on the first value only stays there
        ("jitter=0,2", ("0", "2")),
        ("jitter=1samples,40ms", ('"1samples"', '"40ms"')),
    ],
)
def test_values_with_a_unit_become_toml_strings_and_bare_numbers_stay(
    text: str, values: tuple[str, ...]
) -> None:
    assert parse_vary(text).values == values


@pytest.mark.parametrize(
    ("alias", "fields"),
    [
        ("latency", ("faults.camera_latency",)),
        ("camera_latency", ("faults.camera_latency",)),
        ("command_latency", ("faults.command_latency",)),
        ("jitter", ("faults.camera_jitter",)),
        ("drop", ("faults.command_drop_rate",)),
        ("drop_rate", ("faults.command_drop_rate",)),
        ("frame_drop", ("faults.frame_drop_rate",)),
        ("period", ("controller.period_s",)),
        ("period_s", ("controller.period_s",)),
        ("noise", ("plant.noise.clip_px",)),
        ("j_hat", ("controller.x.j_hat_px_per_mm", "controller.y.j_hat_px_per_mm")),
        ("seed", ("run.seed",)),
    ],
)
def test_an_alias_names_its_scenario_fields(alias: str, fields: tuple[str, ...]) -> None:
    axis = parse_vary(f"{alias}=1,2")
    assert axis.name == alias
    assert axis.fields == fields


def test_a_dotted_field_that_is_no_alias_is_used_as_given() -> None:
    axis = parse_vary(" controller.u_max_mm_s = 50 , 80 ")
    assert axis == Axis("controller.u_max_mm_s", ("controller.u_max_mm_s",), ("50", "80"))


@pytest.mark.parametrize("text", ["latency", "latency=", "=1,2", " =1", "latency= , ,", ""])
def test_a_vary_without_a_field_or_values_is_refused(text: str) -> None:
    with pytest.raises(ConfigError, match=r"expected FIELD=V1,V2,\.\.\."):
        parse_vary(text)


# --- the grid -----------------------------------------------------------------------


def test_the_grid_is_the_product_of_the_axes_in_row_major_order() -> None:
    axes = [parse_vary("latency=0,20,40ms"), parse_vary("seed=1,2")]
    points = grid(axes)
    assert len(points) == 6
    assert points[:3] == [
        {"latency": '"0ms"', "seed": "1"},
        {"latency": '"0ms"', "seed": "2"},
        {"latency": '"20ms"', "seed": "1"},
    ]
    assert points[-1] == {"latency": '"40ms"', "seed": "2"}


def test_an_empty_grid_has_one_point_with_nothing_varied() -> None:
    assert grid([]) == [{}]


def test_a_point_sets_every_field_of_its_axes() -> None:
    axes = [parse_vary("j_hat=0.5,0.9"), parse_vary("latency=2,4")]
    assert point_overrides(axes, {"j_hat": "0.9", "latency": "4"}) == [
        "controller.x.j_hat_px_per_mm=0.9",
        "controller.y.j_hat_px_per_mm=0.9",
        "faults.camera_latency=4",
    ]


@pytest.mark.parametrize(
    ("value", "number"),
    [('"20ms"', 20.0), ('"0.04s"', 40.0), ('"3samples"', 60.0), ("0.5", 0.5), ("7", 7.0)],
)
def test_grid_values_plot_as_milliseconds_or_plain_numbers(value: str, number: float) -> None:
    assert axis_number(value, period_s=0.02) == pytest.approx(number, rel=1e-12)


def test_a_value_that_is_no_number_plots_as_nan() -> None:
    assert math.isnan(axis_number('"default"', period_s=0.02))


# --- a sweep, in this process ---------------------------------------------------------


@pytest.fixture(scope="module")
def latency_sweep(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[dict[str, Any]]]:
    out = tmp_path_factory.mktemp("sweep")
    executor = InlineExecutor()
    rows = run_sweep(
        "paper-static",
        [parse_vary("latency=0,2")],
        out,
        overrides=(*SHORT, 'run.time_mode="realtime"'),
        executor=executor,
        progress=False,
    )
    assert len(executor.calls) == 2
    assert not executor.was_shut_down  # a given executor is the caller's to close
    return out, rows


def test_a_sweep_writes_one_csv_row_per_point_with_the_quality_columns(
    latency_sweep: tuple[Path, list[dict[str, Any]]],
) -> None:
    out, rows = latency_sweep
    with (out / "sweep.csv").open(newline="", encoding="utf-8") as handle:
        reader = csv.DictReader(handle)
        table = list(reader)
    assert reader.fieldnames == ["latency", *QUALITY_COLUMNS, "out_dir"]
    assert [r["latency"] for r in table] == ["0", "2"]
    assert [r["out_dir"] for r in table] == [str(out / "point-000"), str(out / "point-001")]
    # 0.4 s is too short to reach 10 px: "not reached" is a blank cell, not "None"
    assert [r["samples_to_threshold"] for r in table] == ["", ""]
    assert [r["settled"] for r in table] == ["False", "False"]
    for row, cells in zip(rows, table, strict=True):
        assert float(cells["rms_error_px"]) == pytest.approx(row["rms_error_px"], rel=1e-12)
        assert float(cells["peak_control_mm_s"]) > 0.0
    assert (out / "sweep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_each_point_is_its_own_lockstep_run_with_the_point_s_latency(
    latency_sweep: tuple[Path, list[dict[str, Any]]],
) -> None:
    _, rows = latency_sweep
    assert [r["e2e_latency_p50_ms"] for r in rows] == pytest.approx([0.0, 40.0], abs=1e-9)
    assert [r["period_s"] for r in rows] == [0.02, 0.02]
    for row in rows:
        meta = read_run_meta(row["out_dir"])
        assert meta["time_mode"] == "lockstep"  # whatever the overrides said
        samples = read_run_log(Path(row["out_dir"]) / "run.csv")["sample"]
        assert np.count_nonzero(samples >= 0) == 20  # the approach's, after the probe's
    # the delayed camera makes the hand react later: the two runs differ
    assert rows[0]["rms_error_px"] != rows[1]["rms_error_px"]


def test_a_sweep_is_deterministic_for_a_seed(tmp_path: Path) -> None:
    rows = run_sweep(
        "paper-static",
        [parse_vary("seed=3,3")],
        tmp_path,
        overrides=SHORT,
        executor=InlineExecutor(),
        progress=False,
    )
    assert [r["seed"] for r in rows] == ["3", "3"]
    assert _quality(rows[0]) == _quality(rows[1])
    other = run_sweep(
        "paper-static",
        [parse_vary("seed=4")],
        tmp_path / "other",
        overrides=SHORT,
        executor=InlineExecutor(),
        progress=False,
    )
    assert other[0]["rms_error_px"] != rows[0]["rms_error_px"]  # the seed does matter


def test_a_failing_point_propagates_its_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="duration_s"):
        run_sweep(
            "paper-static",
            [parse_vary("run.duration_s=0.4,-1")],
            tmp_path,
            executor=InlineExecutor(),
            progress=False,
        )
    assert not (tmp_path / "sweep.csv").exists()


class _InterruptedExecutor(InlineExecutor):
    """Runs the first task; the second is where the user pressed Ctrl-C."""

    def submit(self, fn: Callable[..., T], /, *args: Any, **kwargs: Any) -> Future[T]:
        if len(self.calls) == 1:
            self.calls.append(args)
            future: Future[T] = Future()
            future.set_exception(KeyboardInterrupt())
            return future
        return super().submit(fn, *args, **kwargs)


def test_ctrl_c_keeps_the_table_of_the_points_done(tmp_path: Path) -> None:
    axes = [parse_vary("latency=0,1,2")]
    with pytest.raises(KeyboardInterrupt):
        run_sweep(
            "paper-static",
            axes,
            tmp_path,
            overrides=["run.duration_s=0.2"],
            executor=_InterruptedExecutor(),
            progress=False,
        )
    lines = (tmp_path / "sweep.csv").read_text().splitlines()
    # the header and the points that had finished (the inline executor ran the third
    # before the interrupted second was looked at); the interrupted one is not there
    assert [line.split(",")[0] for line in lines] == ["latency", "0", "2"]
