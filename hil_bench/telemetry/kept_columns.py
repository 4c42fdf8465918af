"""The columns a run's end needs, kept in memory as the rows are written.

A run's summary, verdicts, timing report and figures read some 30-40 of the log's
60-odd columns. :class:`KeptColumns` keeps those while the loop writes the log, so
the end of a run computes them from memory instead of reading ``run.csv`` back
(which cost about 10 us a row here, 6 % of an analytic lockstep tick; keeping
costs about 2 us). Rows wait as
tuples only until :data:`PACK_ROWS` of them are packed into one float64 block, so the
memory is 8 bytes a kept cell, as :func:`~hil_bench.telemetry.runlog.read_run_log`'s.

The values are those written: a float as it is (``repr`` round-trips it, so the read
back value is the same), an integer or boolean as a float, ``None`` (an empty cell)
as NaN. Every column is float64, where the reader types an all-integer column
int64; every consumer converts to float64. A killed run has no kept columns:
``hil-bench summarize`` reads its log.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from typing import Final

import numpy as np

from hil_bench.errors import ConfigError
from hil_bench.telemetry.runlog import Cell
from hil_bench.types import FloatArray

__all__ = ["PACK_ROWS", "KeptColumns"]

PACK_ROWS: Final = 256
"""Rows kept as tuples before they are packed into the float64 block."""

MAX_FIRST_ROWS: Final = 1 << 16
"""The most rows allocated for at first (a 1 h run at 1 kHz grows to its 3.6 M rows
by doubling, rather than asking for them all before its first tick)."""


class KeptColumns:
    """Some columns of every row written, as float64 arrays.

    Parameters
    ----------
    columns : the names to keep (a row that lacks one keeps NaN for it).
    capacity_rows : rows to allocate for at first (the run's expected ticks); the
        block doubles when a run goes beyond it.
    """

    def __init__(self, columns: Collection[str], capacity_rows: int = 1024) -> None:
        if isinstance(columns, str):
            raise ConfigError(f"kept columns {columns!r}: give a collection of names")
        self._names: tuple[str, ...] = tuple(sorted(columns))
        capacity_rows = min(max(capacity_rows, PACK_ROWS), MAX_FIRST_ROWS)
        self._block = np.empty((len(self._names), capacity_rows))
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
        end = self._rows + len(waiting)
        if end > self._block.shape[1]:
            grown = np.empty((self._block.shape[0], max(end, 2 * self._block.shape[1])))
            grown[:, : self._rows] = self._block[:, : self._rows]
            self._block = grown
        self._block[:, self._rows : end] = cells.T
        self._rows = end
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

    def columns(self) -> dict[str, FloatArray]:
        """``{name: float64 array of shape (rows,)}``, every kept column (views of the
        block: valid until the next :meth:`add`).

        Raises:
            ConfigError: a row had a cell that is no number (:attr:`intact`).
        """
        self._pack()
        if self._refused is not None:
            raise ConfigError(self._refused)
        if self._rows < self._block.shape[1] // 2:  # (a run stopped early: not its capacity)
            self._block = self._block[:, : self._rows].copy()
        return {name: self._block[k, : self._rows] for k, name in enumerate(self._names)}
