"""Kept columns: what a run's end reads, kept as the rows are written, equal to the log."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_array_equal

from hil_bench.errors import ConfigError
from hil_bench.telemetry import RunLogWriter, read_run_log
from hil_bench.telemetry.kept_columns import PACK_ROWS, KeptColumns

_CELLS = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(2**40), max_value=2**40),
    st.floats(allow_nan=False, allow_infinity=True),
)


@settings(max_examples=40, deadline=None)
@given(
    rows=st.lists(st.fixed_dictionaries({}, optional={"a": _CELLS, "b": _CELLS}), max_size=600),
    constant_from=st.integers(min_value=0, max_value=600),
)
def test_kept_columns_equal_the_log_read_back(
    tmp_path_factory: pytest.TempPathFactory, rows: list[dict[str, object]], constant_from: int
) -> None:
    for row in rows[constant_from:]:  # (a tail of one value: packed as a constant stretch)
        row["b"] = 2.5
    path = tmp_path_factory.mktemp("log") / "run.csv"
    kept = KeptColumns({"a", "b"})
    with RunLogWriter(path, ("sample", "a", "b")) as log:
        for k, row in enumerate(rows):
            full = {"sample": k, **row}
            log.write(full)  # type: ignore[arg-type]
            kept.add(full)  # type: ignore[arg-type]
    assert len(kept) == len(rows)
    read = read_run_log(path, {"a", "b"})
    columns = kept.columns()
    assert set(columns) == {"a", "b"}
    for name in ("a", "b"):
        assert columns[name].dtype == np.float64
        assert_array_equal(columns[name], read[name].astype(np.float64))


def test_a_row_without_a_kept_column_keeps_nan_for_it() -> None:
    kept = KeptColumns(["error_px", "t_s"])
    kept.add({"t_s": 0.5})
    columns = kept.columns()
    assert np.isnan(columns["error_px"][0])
    assert columns["t_s"][0] == 0.5


def test_the_columns_keep_every_row_in_order_past_many_packs() -> None:
    kept = KeptColumns(["sample"])
    n = 3 * PACK_ROWS + 7
    for k in range(n):
        kept.add({"sample": k})
    assert_array_equal(kept.columns()["sample"], np.arange(n, dtype=np.float64))


def test_stretches_of_one_value_read_back_bit_for_bit(tmp_path: Path) -> None:
    # a column constant in some packs and not in others; NaN runs; signed zeros
    path = tmp_path / "run.csv"
    kept = KeptColumns({"a", "flag"})
    with RunLogWriter(path, ("a", "flag")) as log:
        for k in range(5 * PACK_ROWS + 3):
            part = k // PACK_ROWS
            a = (1.5, None, float(k), -0.0 if k % 2 else 0.0, 1.5, 7.0)[part]
            row = {"a": a, "flag": 0}
            log.write(row)  # type: ignore[arg-type]
            kept.add(row)  # type: ignore[arg-type]
    read = read_run_log(path)
    columns = kept.columns()
    for name in ("a", "flag"):
        expected = read[name].astype(np.float64)
        assert columns[name].shape == expected.shape
        assert_array_equal(columns[name], expected)
        assert_array_equal(np.signbit(columns[name]), np.signbit(expected))


def test_a_column_of_one_value_takes_no_memory_a_row() -> None:
    kept = KeptColumns({"stale", "t_s"})
    for k in range(60_000):
        kept.add({"stale": 0, "t_s": k * 0.02})
    columns = kept.columns()
    assert columns["stale"].strides == (0,)  # one value, seen as 60 000
    assert_array_equal(columns["stale"], np.zeros(60_000))
    assert columns["t_s"].nbytes == 8 * 60_000


def test_a_single_precision_column_takes_half_the_memory_and_rounds_to_float32() -> None:
    kept = KeptColumns({"eso_z1_x_px", "t_s", "flag"}, single={"eso_z1_x_px", "flag"})
    values = np.random.default_rng(3).normal(100.0, 30.0, 1000)
    for k, v in enumerate(values):
        kept.add({"eso_z1_x_px": float(v), "t_s": k * 0.02, "flag": 1})
    kept.add({"t_s": 20.0})  # (a row without the column: NaN, in float32 too)
    columns = kept.columns()
    assert columns["eso_z1_x_px"].dtype == np.float32
    assert columns["eso_z1_x_px"].nbytes == 4 * 1001
    assert_array_equal(columns["eso_z1_x_px"][:1000], values.astype(np.float32))
    assert np.isnan(columns["eso_z1_x_px"][1000])
    assert columns["t_s"].dtype == np.float64  # (the others as written, bit for bit)
    assert columns["t_s"][999] == 999 * 0.02
    assert columns["flag"].dtype == np.float32
    assert_array_equal(columns["flag"][:1000], np.ones(1000, dtype=np.float32))


def test_a_single_precision_column_joins_constant_and_varying_stretches_quietly() -> None:
    import warnings

    kept = KeptColumns({"z2"}, single={"z2"})
    cells = [2.5] * PACK_ROWS + [float(k) for k in range(PACK_ROWS)] + [1e300] * PACK_ROWS
    for cell in cells:
        kept.add({"z2": cell})
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # (beyond float32 is inf, without a warning)
        z2 = kept.columns()["z2"]
    assert z2.dtype == np.float32
    assert z2.shape == (3 * PACK_ROWS,)
    assert_array_equal(z2[:PACK_ROWS], np.float32(2.5))
    assert_array_equal(z2[PACK_ROWS : 2 * PACK_ROWS], np.arange(PACK_ROWS, dtype=np.float32))
    assert np.isposinf(z2[2 * PACK_ROWS :]).all()
    with pytest.raises(ConfigError, match="'z2'"):
        KeptColumns({"z2"}, single="z2")


@pytest.mark.parametrize(("cell", "shown"), [("yes", "'yes'"), (10**400, "1000")])
def test_a_cell_that_is_no_float_stops_the_keeping_and_is_named(cell: object, shown: str) -> None:
    kept = KeptColumns(["stale", "t_s"])
    kept.add({"t_s": 0.0, "stale": cell})  # type: ignore[dict-item]
    for k in range(PACK_ROWS):  # the run goes on; nothing raises while it does
        kept.add({"t_s": float(k), "stale": 0})
    assert not kept.intact
    with pytest.raises(ConfigError, match=rf"column 'stale': cell {shown}.* is not a float64"):
        kept.columns()


def test_a_single_name_is_refused_as_the_column_collection() -> None:
    with pytest.raises(ConfigError, match="collection of names"):
        KeptColumns("error_px")


def test_the_columns_are_read_only_and_not_copied_again() -> None:
    kept = KeptColumns({"stale", "t_s"})
    for k in range(PACK_ROWS + 3):
        kept.add({"stale": 0, "t_s": k * 0.02})
    first = kept.columns()
    for name in ("stale", "t_s"):
        assert not first[name].flags.writeable
        with pytest.raises(ValueError, match="read-only"):
            first[name][0] = 9.0
    again = kept.columns()
    assert again["t_s"] is first["t_s"]  # (a second call does not copy it again)
    kept.add({"stale": 1, "t_s": 99.0})  # rows added after: in the next columns
    assert_array_equal(kept.columns()["t_s"][-2:], [(PACK_ROWS + 2) * 0.02, 99.0])


def test_no_rows_kept_gives_empty_columns() -> None:
    kept = KeptColumns(["t_s"])
    assert kept.columns()["t_s"].shape == (0,)
