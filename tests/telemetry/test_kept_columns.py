"""Kept columns: what a run's end reads, kept as the rows are written, equal to the log."""

from __future__ import annotations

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
    capacity=st.integers(min_value=1, max_value=700),
)
def test_kept_columns_equal_the_log_read_back(
    tmp_path_factory: pytest.TempPathFactory, rows: list[dict[str, object]], capacity: int
) -> None:
    path = tmp_path_factory.mktemp("log") / "run.csv"
    kept = KeptColumns({"a", "b"}, capacity_rows=capacity)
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


def test_the_columns_grow_past_the_first_capacity_in_order() -> None:
    kept = KeptColumns(["sample"], capacity_rows=10)
    n = 3 * PACK_ROWS + 7
    for k in range(n):
        kept.add({"sample": k})
    assert_array_equal(kept.columns()["sample"], np.arange(n, dtype=np.float64))


@pytest.mark.parametrize(("cell", "shown"), [("yes", "'yes'"), (10**400, "1000")])
def test_a_cell_that_is_no_float_stops_the_keeping_and_is_named(cell: object, shown: str) -> None:
    kept = KeptColumns(["stale", "t_s"])
    kept.add({"t_s": 0.0, "stale": cell})  # type: ignore[dict-item]
    for k in range(PACK_ROWS):  # the run goes on; nothing raises while it does
        kept.add({"t_s": float(k), "stale": 0})
    assert not kept.intact
    with pytest.raises(ConfigError, match=rf"column 'stale': cell {shown}.* is not a float64"):
        kept.columns()


def test_the_columns_of_a_run_that_stopped_early_do_not_hold_its_whole_capacity() -> None:
    kept = KeptColumns(["t_s"], capacity_rows=60_000)
    for k in range(300):
        kept.add({"t_s": k * 0.02})
    t_s = kept.columns()["t_s"]
    assert t_s.shape == (300,)
    assert t_s.base is not None
    assert t_s.base.size == 300  # (a copy of the 300 rows, not a view of 60 000)


def test_a_single_name_is_refused_as_the_column_collection() -> None:
    with pytest.raises(ConfigError, match="collection of names"):
        KeptColumns("error_px")


def test_no_rows_kept_gives_empty_columns() -> None:
    kept = KeptColumns(["t_s"], capacity_rows=100)
    assert kept.columns()["t_s"].shape == (0,)
