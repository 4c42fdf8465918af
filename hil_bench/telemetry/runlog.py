"""The per-sample run log: a CSV written as the run goes, and its reader.

A run log is one header line (the column names) followed by one line per
sample. :class:`RunLogWriter` writes the header when it opens. By default it
hands every row to the operating system at once (``file.flush()``); with
``flush_interval_s`` it keeps rows in memory and hands them over together: at
the first row written that much wall time after the last hand-over, from a
flusher thread every interval while rows wait (so a loop blocked on its plant
does not hold them back), and at :meth:`RunLogWriter.flush` and close. A run
that is interrupted -- Ctrl-C, an exception, even ``SIGKILL`` of the process --
therefore leaves on disk every sample it took (per-row flushing), or all but
those of the last ``flush_interval_s`` of wall time (the bound a lockstep run
uses, 0.1 s). Only a power loss can lose the rows that were not yet
``fsync``-ed; the writer ``fsync``-s at close and, if asked, every N rows.

Cells are written exactly: floats with ``repr`` (which round-trips), integers
and booleans as integer literals, ``None`` as an empty cell, strings quoted as
CSV needs. The same rows therefore give byte-identical files.

:func:`read_run_log` returns one :class:`numpy.ndarray` per column and
tolerates a last line cut short by a kill.

The column names and units are listed in ``docs/telemetry.md``.
"""

from __future__ import annotations

import csv
import itertools
import math
import os
import re
import threading
import time
from collections.abc import Callable, Collection, Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Final, TextIO

import numpy as np
from numpy.typing import NDArray

from hil_bench.errors import ConfigError, LifecycleError, ProtocolError

__all__ = [
    "RUN_LOG_COLUMNS",
    "RUN_LOG_FILENAME",
    "Cell",
    "RunLogWriter",
    "read_run_log",
]

#: Default file name of the run log inside a run's output folder.
RUN_LOG_FILENAME: Final = "run.csv"

#: The standard columns, in file order. Units are in the names; see docs/telemetry.md.
RUN_LOG_COLUMNS: Final[tuple[str, ...]] = (
    "sample",
    "t_s",
    "ref_x_px",
    "ref_y_px",
    "hand_x_px",
    "hand_y_px",
    "true_hand_x_px",
    "true_hand_y_px",
    "true_ref_x_px",
    "true_ref_y_px",
    "td_x1_x_px",
    "td_x1_y_px",
    "td_x2_x_px_s",
    "td_x2_y_px_s",
    "eso_z1_x_px",
    "eso_z1_y_px",
    "eso_z2_x_px_s",
    "eso_z2_y_px_s",
    "dist_true_x_px_s",
    "dist_true_y_px_s",
    "u_x_mm_s",
    "u_y_mm_s",
    "cmd_vx_mm_s",
    "cmd_vy_mm_s",
    "cmd_vz_mm_s",
    "error_px",
    "true_error_px",
    "t_acquire_s",
    "t_detect_s",
    "t_control_s",
    "t_send_s",
    "period_s",
    "period_error_s",
    "overrun",
    "latency_s",
    "obs_seq",
    "capture_s",
    "frame_age_s",
    "stale",
    "applied_seq",
    "applied_s",
    "e2e_latency_s",
    "lost_commands",
    # the hand's position the robot reported, base frame (its joints: run_log_columns)
    "hand_x_mm",
    "hand_y_mm",
    "hand_z_mm",
    # a law's image-Jacobian estimate and the plant's true one (docs/baselines.md)
    *(f"jhat_{i}{r}_px_per_mm" for i in "xy" for r in "xyz"),
    *(f"true_j_{i}{r}_px_per_mm" for i in "xy" for r in "xyz"),
)

#: One cell of a row: a number, a string, or ``None`` for an empty cell.
Cell = float | int | str | None

_NAME_RE: Final = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_NOT_INTEGER_TEXT: Final = re.compile(r"[^0-9+\-,]")
_NEEDS_QUOTES: Final = re.compile(r'[",\r\n]')


def _format_cell(value: object) -> str:
    """One cell's text: exact for floats (``repr``), empty for ``None``."""
    if value is None:
        return ""
    if isinstance(value, float):  # also numpy.float64, a float subclass
        return float.__repr__(value)
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, int):
        return int.__repr__(value)
    if isinstance(value, str):
        if _NEEDS_QUOTES.search(value):
            return '"' + value.replace('"', '""') + '"'
        return value
    if isinstance(value, np.bool_):
        return "1" if value else "0"
    if isinstance(value, np.integer):
        return str(int(value))
    if isinstance(value, np.floating):
        return float.__repr__(float(value))
    raise ConfigError(f"run log cell {value!r}: must be float, int, str or None")


def _check_columns(columns: Sequence[str]) -> tuple[str, ...]:
    names = tuple(columns)
    if not names:
        raise ConfigError("run log columns: at least one column is needed")
    seen: set[str] = set()
    for name in names:
        if not isinstance(name, str) or not _NAME_RE.match(name):
            raise ConfigError(f"run log column {name!r}: must be an identifier ([A-Za-z_]\\w*)")
        if name in seen:
            raise ConfigError(f"run log column {name!r}: given twice")
        seen.add(name)
    return names


class RunLogWriter:
    """Writes a run log row by row; every row reaches the OS before ``write`` returns.

    Use as a context manager::

        with RunLogWriter(out_dir / RUN_LOG_FILENAME) as log:
            log.write({"sample": k, "t_s": t_s, "error_px": e_px})

    Parameters
    ----------
    path : path of the CSV file; its folder is created; an existing file is replaced.
    columns : column names in file order (identifiers, unique). Default
        :data:`RUN_LOG_COLUMNS`.
    fsync_every_rows : int >= 1 or None. ``fsync`` after every this many rows
        (survives power loss, costs a disk write each time). ``None`` (default):
        only at close.
    flush_interval_s : s, >= 0. 0 (default): every row is flushed to the OS before
        ``write`` returns. Above 0: rows are kept and flushed together by the first
        ``write`` at least this long (on ``clock``) after the last flush, by a flusher
        thread every ``flush_interval_s`` of wall time while rows wait (so also while
        none is written), by :meth:`flush` and by :meth:`close` -- a kill loses at most
        the rows of the last ``flush_interval_s``.
    clock : the wall clock for ``flush_interval_s``, s (default ``time.monotonic``).

    The header is written (and flushed) when the writer is constructed.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        columns: Sequence[str] = RUN_LOG_COLUMNS,
        *,
        fsync_every_rows: int | None = None,
        flush_interval_s: float = 0.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self._columns = _check_columns(columns)
        self._column_set = frozenset(self._columns)
        if fsync_every_rows is not None and fsync_every_rows < 1:
            raise ConfigError(f"fsync_every_rows = {fsync_every_rows!r}: must be >= 1 or None")
        if not (math.isfinite(flush_interval_s) and flush_interval_s >= 0.0):
            raise ConfigError(f"flush_interval_s = {flush_interval_s!r}: must be finite and >= 0")
        self._fsync_every_rows = fsync_every_rows
        self._flush_interval_s = flush_interval_s
        self._clock = clock
        self._pending: list[str] = []
        self._flushed_at_s = self._clock()
        self._path = Path(path)
        self._path.parent.mkdir(parents=True, exist_ok=True)
        self._rows_written = 0
        self._file: TextIO | None = open(  # noqa: SIM115 - closed in close()
            self._path, "w", encoding="utf-8", newline=""
        )
        self._file.write(",".join(self._columns) + "\n")
        self._file.flush()
        # with an interval, a flusher thread hands kept rows over on time even while no
        # row is written (a lockstep loop blocked on its plant); the lock orders it with
        # write() and close()
        self._lock = threading.Lock()
        self._stopped = threading.Event()
        self._flusher: threading.Thread | None = None
        if flush_interval_s > 0.0:
            self._flusher = threading.Thread(
                target=self._flush_on_time, name=f"run log {self._path.name}", daemon=True
            )
            self._flusher.start()

    def _flush_on_time(self) -> None:
        while not self._stopped.wait(self._flush_interval_s):
            with self._lock:
                if self._file is not None and self._pending:
                    self._flush_locked()

    @property
    def path(self) -> Path:
        """The CSV file being written."""
        return self._path

    @property
    def columns(self) -> tuple[str, ...]:
        """Column names in file order."""
        return self._columns

    @property
    def rows_written(self) -> int:
        """Number of rows written so far (the header not counted)."""
        return self._rows_written

    @property
    def closed(self) -> bool:
        """True once :meth:`close` has run."""
        return self._file is None

    def write(self, row: Mapping[str, Cell]) -> None:
        """Append one sample; flush it to the OS now, or with the next flush
        (``flush_interval_s``).

        ``row`` maps column names to values; a column it lacks is written as an
        empty cell. A key that is not a column raises :class:`ConfigError`
        naming the key; nothing of that row is written. Writing after
        :meth:`close` raises :class:`LifecycleError`.
        """
        file = self._file
        if file is None:
            raise LifecycleError(f"run log {self._path}: write after close")
        if not self._column_set.issuperset(row.keys()):
            unknown = sorted(str(k) for k in row.keys() - self._column_set)
            raise ConfigError(
                f"run log column {unknown[0]!r}: not a column of {self._path.name}"
                + (f" (also unknown: {', '.join(unknown[1:])})" if len(unknown) > 1 else "")
            )
        float_repr, int_repr, other = float.__repr__, int.__repr__, _format_cell
        line = (
            ",".join(
                [
                    float_repr(c)
                    if type(c) is float
                    else ("" if c is None else (int_repr(c) if type(c) is int else other(c)))
                    for c in map(row.get, self._columns)
                ]
            )
            + "\n"
        )
        self._rows_written += 1
        fsync = (
            self._fsync_every_rows is not None and self._rows_written % self._fsync_every_rows == 0
        )
        if self._flush_interval_s == 0.0:
            file.write(line)
            file.flush()
        else:
            with self._lock:
                self._pending.append(line)
                if not fsync and self._clock() - self._flushed_at_s < self._flush_interval_s:
                    return
                self._flush_locked()
        if fsync:
            os.fsync(file.fileno())

    def flush(self) -> None:
        """Hand the rows kept so far to the OS (``file.flush()``)."""
        with self._lock:
            self._flush_locked()

    def _flush_locked(self) -> None:
        file = self._file
        if file is None:
            return
        if self._pending:
            file.write("".join(self._pending))
            self._pending.clear()
        file.flush()
        self._flushed_at_s = self._clock()

    def write_many(self, rows: Iterable[Mapping[str, Cell]]) -> None:
        """Write several rows, each as :meth:`write` does."""
        for row in rows:
            self.write(row)

    def close(self) -> None:
        """Flush, ``fsync`` and close the file. Safe to call more than once."""
        self._stopped.set()
        if self._flusher is not None and self._flusher is not threading.current_thread():
            self._flusher.join()
        file = self._file
        if file is None:
            return
        try:
            self.flush()
            os.fsync(file.fileno())
        finally:
            self._file = None
            file.close()

    def __enter__(self) -> RunLogWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def _column_array(cells: list[str]) -> NDArray[np.generic]:
    """Typed array of one column: int64 if every cell is an integer literal,
    float64 (empty cell -> NaN) if every cell parses as a float, else str.

    numpy parses the cells (``int()`` / ``float()`` on each, in C); a column it reads
    as integers is kept as such only if its text holds nothing but digits and signs
    (``int()`` also takes ``1_000`` and spaces, which are no integer literal here)."""
    if cells:
        try:
            ints = np.array(cells, dtype=np.int64)
        except (ValueError, OverflowError):  # (beyond int64: a float column, as ever)
            pass
        else:
            if not _NOT_INTEGER_TEXT.search(",".join(cells)):
                return ints
    try:
        return np.array(cells, dtype=np.float64)
    except ValueError:  # an empty cell (NaN here), or text
        pass
    try:
        return np.array([float(c) if c else np.nan for c in cells], dtype=np.float64)
    except ValueError:
        return np.array(cells, dtype=np.str_)


READ_CHUNK_ROWS: Final = 1024
"""Rows the reader parses at a time: its memory is this many rows of text plus the
columns as typed arrays (8 bytes a cell), not the whole file's text and cells."""


def _complete_lines(handle: TextIO) -> Iterable[str]:
    """The file's lines, less a last one without its line end (a write the run's
    end cut short)."""
    previous: str | None = None
    for line in handle:
        if previous is not None:
            yield previous
        previous = line
    if previous is not None and previous.endswith(("\n", "\r")):
        yield previous


def _count_rows(path: Path) -> tuple[int, bool]:
    """The data rows of a log, its newlines less the header's (a last line without its
    newline is not counted, as :func:`read_run_log` drops it), and whether any cell is
    quoted (a ``"`` anywhere: then the lines are parsed as CSV, not split).

    Raises:
        ProtocolError: an unquoted log has a line that ends in a carriage return alone
            (its rows would not be counted).
    """
    newlines = lone_returns = 0
    quoted = False
    previous = b""
    with path.open("rb") as handle:
        while block := handle.read(1 << 20):
            newlines += block.count(b"\n")
            quoted = quoted or b'"' in block
            joined = previous + block  # (a CR LF split between two blocks)
            lone_returns += joined.count(b"\r") - joined.count(b"\r\n") - previous.count(b"\r")
            previous = block[-1:]
    if lone_returns and not quoted:
        raise ProtocolError(
            f"run log {path}: {lone_returns} line(s) end in a carriage return alone; "
            "a run log's lines end in LF or CR LF"
        )
    return max(newlines - 1, 0), quoted


def _count_records(path: Path) -> int:
    """The data rows of a quoted log as the csv module reads them (any line end, a line
    end inside a quoted cell), less a last line without its line end."""
    with path.open(encoding="utf-8", newline="") as handle:
        return max(sum(1 for _ in csv.reader(_complete_lines(handle))) - 1, 0)


def _wrong_width(path: Path, line: int, found: int, width: int) -> ProtocolError:
    return ProtocolError(f"run log {path}, line {line}: {found} cells, header has {width}")


def _csv_chunks(rows: Iterator[list[str]], width: int, path: Path) -> Iterator[list[list[str]]]:
    """The csv module's rows, :data:`READ_CHUNK_ROWS` at a time, each checked to have
    ``width`` cells (a one-column row with an empty cell is an empty line)."""
    line = 1
    while chunk := list(itertools.islice(rows, READ_CHUNK_ROWS)):
        for k, row in enumerate(chunk):
            if not row and width == 1:
                row.append("")
            if len(row) != width:
                raise _wrong_width(path, line + k + 1, len(row), width)
        line += len(chunk)
        yield chunk


def _split_chunks(
    lines: Iterator[str], width: int, cells: int, path: Path
) -> Iterator[list[list[str]]]:
    """Unquoted lines, :data:`READ_CHUNK_ROWS` at a time, each checked to have ``width``
    cells and split at its commas into its first ``cells`` cells (and the rest of the
    line, unsplit, after them)."""
    line = 1
    while block := list(itertools.islice(lines, READ_CHUNK_ROWS)):
        for k, text in enumerate(block):
            if text.count(",") != width - 1:
                found = text.count(",") + 1 if text.rstrip("\r\n") else 0
                raise _wrong_width(path, line + k + 1, found, width)
        line += len(block)
        yield [text.rstrip("\r\n").split(",", cells) for text in block]


def read_run_log(
    path: str | os.PathLike[str], columns: Collection[str] | None = None
) -> dict[str, NDArray[np.generic]]:
    """Read a run log into one array per column, in file order.

    Returns ``{column: array of shape (n_rows,)}``: every column, or those of
    ``columns`` the file has (a consumer's, e.g. :data:`~hil_bench.telemetry.summary.
    SUMMARY_COLUMNS`: every line's cells are still counted, but the other columns' cells
    are not converted nor kept). A log with no quoted cell (as :class:`RunLogWriter`
    writes them) is split at its commas, up to the last wanted column; one with a
    ``"`` anywhere is parsed by the csv module. A column is ``int64`` when
    every cell is an integer literal (``sample``, ``overrun``), ``float64`` when
    every cell is a number or empty (empty -> NaN; a column with no rows is
    float64), else ``str``.

    A last line without its newline (the run was killed while writing it) is
    dropped. Any other line whose cell count differs from the header raises
    :class:`ProtocolError` naming the line; so does a file with no header. The rows
    are counted first and each column is allocated once; the file is then parsed
    :data:`READ_CHUNK_ROWS` rows at a time into those arrays (a 1200 s run's log is
    60 000 rows: its memory is the columns, 8 bytes a cell, and one chunk's text). A
    column is kept as text only if some cell is not a number.
    """
    path = Path(path)
    if isinstance(columns, str):
        raise ConfigError(f"read_run_log columns={columns!r}: give a collection of names")
    n_rows, quoted = _count_rows(path)
    if quoted:  # (a quoted cell may hold a line end: the records, as the csv module reads them)
        n_rows = _count_records(path)
    with path.open(encoding="utf-8", newline="") as handle:
        text_lines = iter(_complete_lines(handle))
        if quoted:  # a quoted cell may hold a comma or a newline: the csv module's rules
            csv_rows = csv.reader(text_lines)
            header = next(csv_rows, None)
        else:  # the writer's own files: no quotes, so a line is its cells split at commas
            first = next(text_lines, None)
            names = None if first is None else first.rstrip("\r\n")
            header = None if names is None else (names.split(",") if names else [])
        if header is None:
            raise ProtocolError(f"run log {path}: no complete header line")
        width = len(header)
        wanted = [k for k, name in enumerate(header) if columns is None or name in columns]
        # (no more rows than were counted: a file still being written is read as it was)
        chunks = (
            _csv_chunks(itertools.islice(csv_rows, n_rows), width, path)
            if quoted
            else _split_chunks(
                itertools.islice(text_lines, n_rows), width, max(wanted, default=0) + 1, path
            )
        )
        arrays: list[NDArray[np.generic] | None] = [None] * width
        text_columns: set[int] = set()
        filled = 0
        for rows in chunks:
            end = filled + len(rows)
            for k in wanted:
                if k in text_columns:
                    continue  # (read again as text below)
                chunk = _column_array([row[k] for row in rows])
                if chunk.dtype.kind == "U":
                    text_columns.add(k)
                    arrays[k] = None
                    continue
                column = arrays[k]
                if column is None:  # the first chunk sets the type: int64 or float64
                    column = arrays[k] = np.empty(n_rows, dtype=chunk.dtype)
                elif column.dtype != chunk.dtype and column.dtype == np.int64:
                    column = arrays[k] = column.astype(np.float64)  # ints, then a float
                column[filled:end] = chunk
            filled = end
    text = _text_columns(path, sorted(text_columns), filled) if text_columns else {}
    read: dict[str, NDArray[np.generic]] = {}
    for k in wanted:
        column = text.get(k, arrays[k])
        read[header[k]] = np.array([], dtype=np.float64) if column is None else column[:filled]
    return read


def _text_columns(
    path: Path, indices: Sequence[int], n_rows: int
) -> dict[int, NDArray[np.generic]]:
    """Columns ``indices`` of the log's first ``n_rows`` rows as text (for a column with a
    cell that is no number)."""
    with path.open(encoding="utf-8", newline="") as handle:
        reader = csv.reader(_complete_lines(handle))
        next(reader)
        cells: dict[int, list[str]] = {k: [] for k in indices}
        for row in itertools.islice(reader, n_rows):
            for k in indices:
                cells[k].append(row[k] if row else "")
    return {k: np.array(v, dtype=np.str_) for k, v in cells.items()}
