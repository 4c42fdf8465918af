"""The run log: written as the run goes, survives a kill, reads back exactly."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_array_equal

from hil_bench.errors import ConfigError, LifecycleError, ProtocolError
from hil_bench.telemetry import (
    RUN_LOG_COLUMNS,
    RunLogWriter,
    collect_versions,
    read_run_log,
    read_run_meta,
    write_run_meta,
)

_REPO_ROOT = Path(__file__).resolve().parents[2]

_CHILD = """
import os, signal, sys
from hil_bench.telemetry import RunLogWriter
path, n_rows, how = sys.argv[1], int(sys.argv[2]), sys.argv[3]
log = RunLogWriter(path)
for k in range(n_rows):
    log.write({"sample": k, "t_s": k * 0.02, "error_px": 100.0 / (k + 1)})
if how == "sigkill":
    os.kill(os.getpid(), signal.SIGKILL)
os._exit(1)
"""


def _row(k: int) -> dict[str, float | int | None]:
    return {"sample": k, "t_s": k * 0.02, "error_px": 100.0 / (k + 1)}


@pytest.mark.parametrize(
    "how",
    [
        "exit",
        pytest.param(
            "sigkill",
            marks=pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="POSIX only"),
        ),
    ],
)
def test_rows_survive_an_abrupt_end_of_the_writing_process(tmp_path: Path, how: str) -> None:
    path = tmp_path / "run.csv"
    n_rows = 137
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(_REPO_ROOT), env.get("PYTHONPATH")]))
    result = subprocess.run(
        [sys.executable, "-c", _CHILD, str(path), str(n_rows), how],
        check=False,
        timeout=60,
        env=env,
    )
    assert result.returncode != 0  # the child really died without closing the writer
    columns = read_run_log(path)
    assert_array_equal(columns["sample"], np.arange(n_rows))
    expected = np.array([100.0 / (k + 1) for k in range(n_rows)])
    assert_array_equal(columns["error_px"], expected)  # exact: repr round-trips
    assert np.isnan(columns["latency_s"]).all()


def test_rows_survive_keyboard_interrupt_inside_the_with_block(tmp_path: Path) -> None:
    path = tmp_path / "run.csv"
    holder: list[RunLogWriter] = []

    def interrupted_run() -> None:
        with RunLogWriter(path) as log:
            holder.append(log)
            for k in range(10):
                log.write(_row(k))
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        interrupted_run()
    assert holder[0].closed
    assert_array_equal(read_run_log(path)["sample"], np.arange(10))


def test_header_is_on_disk_before_the_first_row(tmp_path: Path) -> None:
    path = tmp_path / "sub" / "run.csv"
    with RunLogWriter(path):
        assert path.read_text() == ",".join(RUN_LOG_COLUMNS) + "\n"
        columns = read_run_log(path)
    assert list(columns) == list(RUN_LOG_COLUMNS)
    assert all(a.shape == (0,) for a in columns.values())


def test_reader_drops_a_truncated_last_line(tmp_path: Path) -> None:
    path = tmp_path / "run.csv"
    with RunLogWriter(path, ["sample", "t_s", "error_px"]) as log:
        for k in range(5):
            log.write(_row(k))
    text = path.read_text()
    path.write_text(text + "5,0.1")  # a kill cut the sixth row short
    columns = read_run_log(path)
    assert_array_equal(columns["sample"], np.arange(5))
    assert_array_equal(columns["t_s"], [k * 0.02 for k in range(5)])
    path.write_text(text[:-1])  # the cut fell just before the last newline
    assert_array_equal(read_run_log(path)["sample"], np.arange(4))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("sample,t_s\n0,0.0\n1\n2,0.04\n", "line 3: 1 cells, header has 2"),
        ("sample,t_s\n0,0.0\n\n2,0.04\n", "line 3: 0 cells, header has 2"),
        ("sample,t_s\n0,0.0\n1,0.02,9\n", "line 3: 3 cells, header has 2"),
        ('sample,t_s\n0,"x"\n1,0.02,9\n', "line 3: 3 cells, header has 2"),
        ("\n1\n2\n", "line 2: 1 cells, header has 0"),  # a blank header names no column
    ],
    ids=["short", "blank", "long", "long-quoted", "blank-header"],
)
def test_reader_refuses_a_line_whose_cells_differ_from_the_header_naming_it(
    tmp_path: Path, text: str, message: str
) -> None:
    path = tmp_path / "run.csv"
    path.write_text(text)
    with pytest.raises(ProtocolError, match=message):
        read_run_log(path)


@pytest.mark.parametrize(
    ("text", "lone"),
    [("sample,t_s\r0,0.0\r1,0.02\r", 3), ("sample,t_s\r\n0,0.0\r1,0.02\r\n", 1)],
    ids=["cr-only", "one-cr-among-crlf"],
)
def test_reader_refuses_lines_that_end_in_a_carriage_return_alone(
    tmp_path: Path, text: str, lone: int
) -> None:
    path = tmp_path / "run.csv"
    path.write_bytes(text.encode())
    with pytest.raises(ProtocolError, match=rf"run.csv: {lone} line\(s\) end in a carriage return"):
        read_run_log(path)


@pytest.mark.parametrize(
    ("text", "names"),
    [
        (b'sample,name\r0,"a"\r1,"b"\r', ["a", "b"]),
        (b'sample,name\r\n0,"a"\r1,"b"\r\n2,"c"\r\n', ["a", "b", "c"]),
        (b'sample,name\n0,"a\nb"\n1,"c"\n', ["a\nb", "c"]),
    ],
    ids=["cr-only", "one-cr-among-crlf", "newline-in-a-cell"],
)
def test_a_quoted_log_reads_every_record_whatever_its_line_ends(
    tmp_path: Path, text: bytes, names: list[str]
) -> None:
    path = tmp_path / "run.csv"
    path.write_bytes(text)
    columns = read_run_log(path)
    assert list(columns["name"]) == names
    assert_array_equal(columns["sample"], np.arange(len(names)))


def test_reader_reads_crlf_lines_even_split_between_its_blocks(tmp_path: Path) -> None:
    path = tmp_path / "run.csv"
    head = b"sample,t_s\r\n"
    zeros = (1 << 20) - len(head) - len(b"0,.0\r")  # the reader reads 1 MiB blocks
    row0 = b"0," + b"0" * zeros + b".0\r"
    assert len(head + row0) == 1 << 20  # (the CR ends the first block, its LF begins the next)
    path.write_bytes(head + row0 + b"\n1,0.02\r\n")
    columns = read_run_log(path)
    assert_array_equal(columns["sample"], [0, 1])
    assert_array_equal(columns["t_s"], [0.0, 0.02])


def test_reader_refuses_a_file_without_header(tmp_path: Path) -> None:
    path = tmp_path / "run.csv"
    path.write_text("sample,t_")
    with pytest.raises(ProtocolError, match="header"):
        read_run_log(path)


def test_unknown_column_is_refused_and_named(tmp_path: Path) -> None:
    path = tmp_path / "run.csv"
    with RunLogWriter(path) as log:
        with pytest.raises(ConfigError, match="'hand_z_px'"):
            log.write({"sample": 0, "hand_z_px": 1.0})
        assert log.rows_written == 0
    assert read_run_log(path)["sample"].shape == (0,)


def test_missing_keys_are_empty_cells_and_types_are_kept(tmp_path: Path) -> None:
    path = tmp_path / "run.csv"
    with RunLogWriter(path, ["sample", "t_s", "overrun", "note"]) as log:
        log.write({"sample": np.int64(0), "t_s": np.float64(0.5), "overrun": True, "note": 'a,"b"'})
        log.write({"sample": 1, "overrun": False, "note": "plain"})
    columns = read_run_log(path)
    assert columns["sample"].dtype == np.int64
    assert columns["overrun"].dtype == np.int64
    assert_array_equal(columns["overrun"], [1, 0])
    assert columns["t_s"][0] == 0.5
    assert np.isnan(columns["t_s"][1])
    assert list(columns["note"]) == ['a,"b"', "plain"]


def test_bad_columns_and_write_after_close_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="'t_s'"):
        RunLogWriter(tmp_path / "a.csv", ["t_s", "t_s"])
    with pytest.raises(ConfigError, match="identifier"):
        RunLogWriter(tmp_path / "b.csv", ["bad,name"])
    with pytest.raises(ConfigError, match="fsync_every_rows"):
        RunLogWriter(tmp_path / "c.csv", fsync_every_rows=0)
    log = RunLogWriter(tmp_path / "d.csv", fsync_every_rows=2)
    log.write_many([_row(0), _row(1), _row(2)])
    log.close()
    log.close()  # twice is fine
    with pytest.raises(LifecycleError, match="after close"):
        log.write(_row(3))
    assert_array_equal(read_run_log(tmp_path / "d.csv")["sample"], [0, 1, 2])


@settings(max_examples=60, deadline=None)
@given(st.lists(st.one_of(st.none(), st.floats(allow_nan=False)), min_size=1, max_size=20))
def test_floats_round_trip_exactly(
    tmp_path_factory: pytest.TempPathFactory, values: list[float | None]
) -> None:
    path = tmp_path_factory.mktemp("rt") / "run.csv"
    with RunLogWriter(path, ["value"]) as log:
        for v in values:
            log.write({"value": v})
    read = read_run_log(path)["value"]
    expected = np.array([np.nan if v is None else v for v in values], dtype=np.float64)
    assert_array_equal(read, expected)


def test_same_rows_give_identical_files(tmp_path: Path) -> None:
    for name in ("a.csv", "b.csv"):
        with RunLogWriter(tmp_path / name) as log:
            log.write_many(_row(k) for k in range(50))
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()


def test_run_meta_round_trips_and_converts_numpy_and_paths(tmp_path: Path) -> None:
    meta = {
        "scenario": "paper-static",
        "seed": np.int64(7),
        "mode": "lockstep",
        "out": tmp_path,
        "initial_px": np.array([0.0, 0.0]),
        "versions": collect_versions(["numpy", "no-such-package-xyz"]),
    }
    path = write_run_meta(tmp_path / "run", meta)
    assert path.name == "meta.json"
    read = read_run_meta(tmp_path / "run")
    assert read["seed"] == 7
    assert read["out"] == str(tmp_path)
    assert read["initial_px"] == [0.0, 0.0]
    assert read["versions"]["numpy"] == np.__version__
    assert read["versions"]["no-such-package-xyz"] == "not installed"
    assert json.loads(path.read_text()) == read
    assert not any(p.name.endswith(".tmp") for p in path.parent.iterdir())


def test_run_meta_refuses_values_that_are_not_json(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="object"):
        write_run_meta(tmp_path, {"bad": object()})
    assert not (tmp_path / "meta.json").exists()


def test_a_long_log_reads_in_chunks_with_the_types_of_a_short_one(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import hil_bench.telemetry.runlog as runlog

    path = tmp_path / "run.csv"
    lines = ["sample,t_s,note,late"]
    for k in range(10):
        note = "x" if k == 7 else str(k)  # text in a later chunk: the column is text
        late = f"{k}.5" if k >= 4 else str(k)  # integers, then floats: float
        lines.append(f"{k},{k * 0.02!r},{note},{late}")
    path.write_text("\n".join(lines) + "\n9999,0.")  # (a cut last line: dropped)
    whole = read_run_log(path)
    monkeypatch.setattr(runlog, "READ_CHUNK_ROWS", 3)
    chunked = read_run_log(path)
    for name in ("sample", "t_s", "note", "late"):
        assert chunked[name].dtype == whole[name].dtype
        assert chunked[name].tolist() == whole[name].tolist()
    assert chunked["sample"].dtype == np.int64
    assert chunked["note"].tolist() == ["0", "1", "2", "3", "4", "5", "6", "x", "8", "9"]
    assert chunked["late"].dtype == np.float64


def test_an_integer_beyond_int64_makes_a_float_column_in_any_chunk(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import hil_bench.telemetry.runlog as runlog

    path = tmp_path / "run.csv"
    path.write_text("sample,big\n0,1.5\n1,2.5\n2,99999999999999999999\n3,4\n")
    monkeypatch.setattr(runlog, "READ_CHUNK_ROWS", 2)
    big = read_run_log(path)["big"]
    assert big.dtype == np.float64
    assert big.tolist() == [1.5, 2.5, 1e20, 4.0]


def test_kept_rows_reach_the_os_at_the_interval_and_at_close(tmp_path: Path) -> None:
    now_s = [0.0]
    path = tmp_path / "run.csv"
    log = RunLogWriter(path, ["sample"], flush_interval_s=3600.0, clock=lambda: now_s[0])
    try:
        log.write({"sample": 0})
        log.write({"sample": 1})
        assert read_run_log(path)["sample"].size == 0  # kept: the interval has not passed
        now_s[0] = 3600.0
        log.write({"sample": 2})  # the first row written an interval after the last flush
        assert_array_equal(read_run_log(path)["sample"], [0, 1, 2])
        log.write({"sample": 3})
        assert read_run_log(path)["sample"].size == 3
    finally:
        log.close()
    assert_array_equal(read_run_log(path)["sample"], [0, 1, 2, 3])


def test_kept_rows_reach_the_os_while_no_row_is_written(tmp_path: Path) -> None:
    # the flusher thread: a loop blocked after its last row does not hold it back
    import threading

    path = tmp_path / "run.csv"
    flushed = threading.Event()
    log = RunLogWriter(path, ["sample"], flush_interval_s=0.01)
    real_flush = log._flush_locked

    def watched() -> None:
        real_flush()
        if read_run_log(path)["sample"].size == 1:
            flushed.set()

    log._flush_locked = watched  # type: ignore[method-assign]
    try:
        log.write({"sample": 0})
        assert flushed.wait(30.0)  # bounded; 0.01 s when the machine is idle
    finally:
        log.close()


def test_a_log_still_being_written_is_read_as_it_was_counted(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import hil_bench.telemetry.runlog as runlog

    path = tmp_path / "run.csv"
    with RunLogWriter(path, ("sample", "t_s")) as log:
        for k in range(5):
            log.write({"sample": k, "t_s": 0.02 * k})
    counted = runlog._count_rows(path)
    with path.open("a", encoding="utf-8") as handle:
        handle.write("5,0.1,extra\n")  # a row written after the count (here: malformed)
    monkeypatch.setattr(runlog, "_count_rows", lambda _: counted)
    columns = read_run_log(path)
    assert columns["sample"].tolist() == [0, 1, 2, 3, 4]


def test_columns_given_as_one_string_are_refused(tmp_path: Path) -> None:
    path = tmp_path / "run.csv"
    with RunLogWriter(path, ("sample", "t_s")) as log:
        log.write({"sample": 0, "t_s": 0.0})
    with pytest.raises(ConfigError, match="give a collection of names"):
        read_run_log(path, "sample")


def test_only_integer_literals_make_an_integer_column(tmp_path: Path) -> None:
    path = tmp_path / "run.csv"
    path.write_text("a,b,c,d\n1,+2,1_000,7\n-3,4, 5,\n", encoding="utf-8")
    columns = read_run_log(path)
    assert columns["a"].dtype == np.int64
    assert columns["a"].tolist() == [1, -3]
    assert columns["b"].dtype == np.int64
    assert columns["b"].tolist() == [2, 4]
    # int() would take these; they are no integer literal: float columns, as written
    assert columns["c"].dtype == np.float64
    assert columns["c"].tolist() == [1000.0, 5.0]
    assert columns["d"].dtype == np.float64
    assert np.isnan(columns["d"][1])


def test_a_quoted_cell_with_commas_and_quotes_reads_back_as_written(tmp_path: Path) -> None:
    path = tmp_path / "run.csv"
    with RunLogWriter(path, ("sample", "note", "t_s")) as log:
        log.write({"sample": 0, "note": 'a "b", c', "t_s": 0.0})
        log.write({"sample": 1, "note": "plain", "t_s": 0.02})
    columns = read_run_log(path, {"note", "t_s"})
    assert list(columns) == ["note", "t_s"]
    assert columns["note"].tolist() == ['a "b", c', "plain"]
    assert columns["t_s"].tolist() == [0.0, 0.02]
