"""The columns a run's end needs, kept in memory as the rows are written.

A run's summary, verdicts, timing report and figures read some 30-40 of the log's
60-odd columns. :class:`KeptColumns` keeps those while the loop writes the log, so
the end of a run computes them from memory instead of reading ``run.csv`` back
(which cost about 10 us a row here, 6 % of an analytic lockstep tick; keeping costs
about 2 us). Rows wait as tuples only until :data:`PACK_ROWS` of them are packed:
each column's stretch of that many rows is kept as a float64 array (8 bytes a cell,
as :func:`~hil_bench.telemetry.runlog.read_run_log`'s; float32 for the columns only
the figures read, if asked), or, where every cell of it is
the same (bit for bit: a blank column, a flag that stayed 0, a fixed target), as that
value and a count. A third of a simulated run's kept columns are constant, so a long
run's memory grows by about two thirds of 8 bytes (4 for a float32 column) a kept cell.

The values are those written: a float as it is (``repr`` round-trips it, so the read
back value is the same), an integer or boolean as a float, ``None`` (an empty cell)
as NaN. Every column is float64, where the reader types an all-integer column
int64; every consumer converts to float64. A killed run has no kept columns:
``hil-bench summarize`` reads its log. Only lockstep runs keep: packing takes
0.3-0.6 ms every 256 rows, inside a tick, and a real-time run reads its log back at
its end instead.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray

from hil_bench.errors import ConfigError
from hil_bench.telemetry.runlog import Cell

__all__ = ["PACK_ROWS", "KeptColumns"]

PACK_ROWS: Final = 256
"""Rows kept as tuples before they are packed, column by column."""

_Stretch = NDArray[np.floating[Any]] | tuple[float, int]
"""A column's packed rows: their values, or one value and how many rows hold it."""


class KeptColumns:
    """Some columns of every row written, as float64 arrays (float32 where asked).

    Parameters
    ----------
    columns : the names to keep (a row that lacks one keeps NaN for it).
    single : those of ``columns`` kept as float32, half the memory a row: columns only
        a figure reads, whose 7 significant digits are more than a pixel needs.
    """

    def __init__(self, columns: Collection[str], *, single: Collection[str] = ()) -> None:
        for given in (columns, single):
            if isinstance(given, str):
                raise ConfigError(f"kept columns {given!r}: give a collection of names")
        self._names: tuple[str, ...] = tuple(sorted(columns))
        self._dtypes = [np.float32 if n in single else np.float64 for n in self._names]
        self._stretches: list[list[_Stretch]] = [[] for _ in self._names]
        self._rows = 0
        self._waiting: list[tuple[Cell, ...]] = []
        self._refused: str | None = None

    @property
    def names(self) -> tuple[str, ...]:
        """The kept columns' names."""
        return self._names

    @property
    def intact(self) -> bool:
        """False once a row had a cell that is no number: keeping stopped there (the
        run goes on; its end reads the log), and :meth:`columns` raises."""
        return self._refused is None

    def add(self, row: Mapping[str, Cell]) -> None:
        """Keep ``row``'s cells of the kept columns (call after the row is written)."""
        self._waiting.append(tuple(map(row.get, self._names)))
        if len(self._waiting) >= PACK_ROWS:
            self._pack()

    def _pack(self) -> None:
        waiting = self._waiting
        if not waiting or self._refused is not None:
            waiting.clear()
            return
        try:
            cells = np.array(waiting, dtype=np.float64)  # (rows, columns); None -> NaN
        except (TypeError, ValueError, OverflowError):
            self._refused = self._not_a_number(waiting)
            waiting.clear()
            return
        n = cells.shape[0]
        bits = cells.view(np.int64)
        constant = (bits == bits[0]).all(axis=0)  # (bit for bit: NaN, and the sign of 0)
        for k, stretches in enumerate(self._stretches):
            if not constant[k]:
                with np.errstate(over="ignore"):  # (beyond float32: inf, as a figure shows it)
                    stretch = cells[:, k].astype(self._dtypes[k])  # (a copy)
                stretch.setflags(write=False)  # (a one-stretch column is handed out as is)
                stretches.append(stretch)
                continue
            value = float(cells[0, k])
            last = stretches[-1] if stretches else None
            if isinstance(last, tuple) and _same_bits(last[0], value):
                stretches[-1] = (value, last[1] + n)
            else:
                stretches.append((value, n))
        self._rows += n
        waiting.clear()

    def _not_a_number(self, rows: list[tuple[Cell, ...]]) -> str:
        for row in rows:
            for name, cell in zip(self._names, row, strict=True):
                try:
                    float(cell if cell is not None else 0.0)
                except (TypeError, ValueError, OverflowError):
                    return f"run log column {name!r}: cell {cell!r} is not a float64"
        return "kept run log columns: a cell is not a float64"  # pragma: no cover

    def __len__(self) -> int:
        return self._rows + len(self._waiting)

    def columns(self) -> dict[str, NDArray[np.floating[Any]]]:
        """``{name: float64 (or float32, ``single``) array of shape (rows,)}``, every kept
        column, read-only. A column that holds one value throughout is a view of that
        value (no memory a row).

        Raises:
            ConfigError: a row had a cell that is no number (:attr:`intact`).
        """
        self._pack()
        if self._refused is not None:
            raise ConfigError(self._refused)
        with np.errstate(over="ignore"):  # (a float32 column's value beyond it: inf)
            return self._joined()

    def _joined(self) -> dict[str, NDArray[np.floating[Any]]]:
        kept: dict[str, NDArray[np.floating[Any]]] = {}
        for name, dtype, stretches in zip(self._names, self._dtypes, self._stretches, strict=True):
            if len(stretches) == 1 and isinstance(stretches[0], tuple):
                value, n = stretches[0]
                kept[name] = np.broadcast_to(dtype(value), (n,))
                continue
            if len(stretches) == 1 and not isinstance(stretches[0], tuple):
                kept[name] = stretches[0]  # (one pack's, or joined by an earlier call)
                continue
            parts = [np.full(s[1], s[0], dtype) if isinstance(s, tuple) else s for s in stretches]
            joined = np.concatenate(parts) if parts else np.empty(0, dtype)
            joined.setflags(write=False)
            if stretches:  # (joined once: the stretches give way to the column)
                stretches[:] = [joined]
            kept[name] = joined
        return kept


def _same_bits(a: float, b: float) -> bool:
    return bool(np.float64(a).view(np.int64) == np.float64(b).view(np.int64))
