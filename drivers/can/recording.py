"""The bus log: every frame to a standard python-can ``.blf`` or ``.asc`` file,
kept durable so that a killed process loses at most :data:`FLUSH_INTERVAL_S`.

python-can's ``BLFWriter`` holds frames in a 128 KiB container until it is full
(about 20 s of this bench's traffic at 62.5 Hz) and writes the file's header
only on ``stop()``: a plant killed with SIGKILL left a 0-byte log, and a log read
while the plant ran missed its newest frames. :class:`BusRecorder` writes the
open container and flushes the file to the operating system at least every
:data:`FLUSH_INTERVAL_S` while frames arrive (and on the next frame or poll
after a quiet spell), and keeps the BLF header current, so the frames' absolute
timestamps survive too. What the kernel holds survives the process being killed;
a power cut is outside this bound (no fsync).

:func:`read_bus_log` reads such a log back, a killed writer's included: a frame
container cut short by the kill ends the reading instead of raising.
"""

from __future__ import annotations

import struct
import threading
import time
import zlib
from pathlib import Path
from typing import Any

import can
from can.io.blf import BLFParseError, BLFWriter
from can.io.generic import FileIOMessageWriter

from hil_bench.errors import ConfigError

__all__ = ["FLUSH_INTERVAL_S", "LOG_SUFFIXES", "BusRecorder", "read_bus_log"]

LOG_SUFFIXES = (".blf", ".asc")
"""Log formats written by :class:`BusRecorder` (by file suffix)."""

FLUSH_INTERVAL_S = 0.5
"""The most frames, in seconds of traffic, a killed process loses from its log."""


class BusRecorder:
    """Records frames to ``path`` (``.blf`` or ``.asc``); thread-safe.

    Raises:
        ConfigError: another suffix.
        OSError: the file cannot be created.
    """

    def __init__(self, path: str | Path, *, flush_interval_s: float = FLUSH_INTERVAL_S) -> None:
        self.path = Path(path)
        if self.path.suffix.lower() not in LOG_SUFFIXES:
            raise ConfigError(f"CAN log {self.path}: use a .blf or .asc file")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.flush_interval_s = float(flush_interval_s)
        self._lock = threading.Lock()
        writer = can.Logger(str(self.path))
        if not isinstance(writer, FileIOMessageWriter):  # .blf and .asc writers are
            writer.stop()
            raise ConfigError(f"CAN log {self.path}: python-can gave no file writer for it")
        self._writer: FileIOMessageWriter[Any] | None = writer
        self._last_flush_s = time.monotonic()
        self._pending = 0
        self._flush_locked()  # the header is on disk from the start

    def record(self, msg: can.Message) -> None:
        """Append one frame (flushing if the last flush is older than the interval)."""
        with self._lock:
            if self._writer is None:
                return
            self._writer.on_message_received(msg)
            self._pending += 1
            self._flush_if_due_locked()

    def flush_if_due(self) -> None:
        """Flush frames recorded more than the interval ago (call it when idle)."""
        with self._lock:
            self._flush_if_due_locked()

    def close(self) -> None:
        """Write everything and the final header, close the file (idempotent)."""
        with self._lock:
            writer, self._writer = self._writer, None
        if writer is not None:
            writer.stop()

    def _flush_if_due_locked(self) -> None:
        if self._pending and time.monotonic() - self._last_flush_s >= self.flush_interval_s:
            self._flush_locked()

    def _flush_locked(self) -> None:
        writer = self._writer
        if writer is None:
            return
        if isinstance(writer, BLFWriter):
            # python-can has no public calls for these: close the open container
            # early, and bring the header (start time, object count) up to date,
            # which BLFWriter otherwise writes only on stop()
            writer._flush()
            end = writer.file.tell()
            writer.file.seek(0)
            writer._write_header(end)
            writer.file.seek(end)
        writer.file.flush()
        self._pending = 0
        self._last_flush_s = time.monotonic()


def read_bus_log(path: str | Path) -> list[can.Message]:
    """The frames of a ``.blf`` or ``.asc`` log, in file order.

    A log whose writer was killed is read up to its last whole container; the
    cut-off tail (at most one flush interval of frames) is dropped, not an error.

    Raises:
        ConfigError: the file is missing or not a CAN log.
    """
    frames: list[can.Message] = []
    try:
        reader = can.LogReader(str(path))
    except (OSError, ValueError, BLFParseError, struct.error) as exc:
        raise ConfigError(f"CAN log {path}: cannot read: {exc}") from None
    try:
        for msg in reader:
            frames.append(msg)
    except (BLFParseError, struct.error, zlib.error, EOFError):
        pass  # a container cut short by a kill: the frames before it stand
    finally:
        reader.stop()
    return frames
