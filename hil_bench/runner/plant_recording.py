"""A recording of the plant side: ``hil-bench plant --record FILE.rrd``.

:class:`PlantRecorder` is the plant server's
:class:`~hil_bench.server.observer.PlantObserver`: the servo thread and the
transport's threads tell it each state report, each command accepted or refused and
each session's open and close, and it only appends them to a list; every
:data:`~hil_bench.runner.recording.BATCH_S` of wall time (or
:data:`~hil_bench.runner.recording.BATCH_ROWS` reports) the list goes to a child
process (:class:`~hil_bench.runner.work_process.WorkProcess`, as a real-time run's
recording does: the servo cycle never waits for the GIL while a batch is converted),
which sends it to rerun (:meth:`~hil_bench.runner.rerun_sink.RerunSink.send_plant`).

Timelines: ``sample``, the plant's state reports counted over the server's life (0,
1, ...), and ``plant_time``, the plant's clock, s, continued across sessions (each
session's plant starts at 0; in the recording session k starts where k - 1 ended, so
the sessions follow each other on one timeline).
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from hil_bench.runner.recording import BATCH_ROWS, BATCH_S, RecordingScene, require_rerun
from hil_bench.runner.work_process import WorkProcess, WorkResult
from hil_bench.server.sample import PlantSample
from hil_bench.types import RobotStatus, Vector3

if TYPE_CHECKING:
    from hil_bench.server.core import SessionOptions

__all__ = ["PlantBatch", "PlantRecorder", "PlantWork"]


@dataclass
class PlantBatch:
    """What the plant did between two hand-overs.

    Attributes:
        first_sample: the ``sample`` (report number) of the first report.
        offsets_s: per report, the session's start on the recording's plant time, s.
        reports: the state reports.
        refused: per report, the session's commands refused so far.
        commands: ``(sample, plant time s, seq, set-point mm/s, kind)`` per command
            accepted (``sample``: the next report's).
        events: ``(sample, plant time s, text, level)``: sessions, refusals, status
            and stop-reason changes.
    """

    first_sample: int
    offsets_s: list[float] = field(default_factory=list)
    reports: list[PlantSample] = field(default_factory=list)
    refused: list[int] = field(default_factory=list)
    commands: list[tuple[int, float, int, Vector3, str]] = field(default_factory=list)
    events: list[tuple[int, float, str, str]] = field(default_factory=list)


class PlantWork:
    """What the plant's recording does with its batches, in the child process.

    Args:
        scene: the plant's static scene (camera, robot).
        path: the ``.rrd`` file to write.

    Raises:
        ConfigError: the recording could not be opened (one line: why).
    """

    def __init__(self, scene: RecordingScene, path: str) -> None:
        from hil_bench.runner.rerun_sink import open_sink

        self._sink = open_sink(scene, path=Path(path), view=False, layout="plant")
        self._reports = 0

    def record(self, batch: PlantBatch) -> None:
        """Send the batch to rerun."""
        self._sink.send_plant(batch)
        self._reports += len(batch.reports)

    def close(self, failure: str | None) -> WorkResult:
        """Flush and close the file."""
        self._sink.close()
        return WorkResult(failure, {"reports": self._reports})


class PlantRecorder:
    """The plant server's recording, made in a child process; a :class:`PlantObserver`.

    Args:
        scene: the plant's static scene (camera, robot).
        path: the ``.rrd`` file to write.
        batch_s: wall time, s, between hand-overs to the child.
        batch_rows: the most reports per hand-over.

    Raises:
        ConfigError: rerun-sdk is not installed (the install command), or the recording
            could not be opened.

    Opened here (the child, the stream, the blueprint and the scene; about 1.5 s), before
    the server serves; call :meth:`close` after the server stopped (its sessions closed).
    """

    def __init__(
        self,
        scene: RecordingScene,
        path: str | Path,
        *,
        batch_s: float = BATCH_S,
        batch_rows: int = BATCH_ROWS,
    ) -> None:
        require_rerun("--record")
        self.path = Path(path)
        self._work = WorkProcess(
            PlantWork, {"scene": scene, "path": str(self.path)}, name="hil-bench-plant-rec"
        )
        self._result: WorkResult | None = None
        self._batch_s, self._batch_rows = batch_s, batch_rows
        self._lock = threading.Lock()
        self._batch = PlantBatch(0)
        self._handed_s = time.monotonic()
        self._offset_s = 0.0  # the session's start on the recording's plant time, s
        self._end_s = 0.0  # the latest plant time recorded, s
        self._status: RobotStatus | None = None
        self._stop_reason = ""

    @property
    def _samples(self) -> int:
        """Reports so far (the batch's first report's number plus those it holds)."""
        return self._batch.first_sample + len(self._batch.reports)

    @property
    def failure(self) -> str | None:
        """Why the recording stopped early, or None (known at :meth:`close`)."""
        return None if self._result is None else self._result.failure

    @property
    def reports(self) -> int:
        """Reports recorded (known at :meth:`close`)."""
        return 0 if self._result is None else self._result.counts.get("reports", 0)

    # ----- the observer (any thread; only appends) -------------------------------------
    def _event(self, plant_time_s: float, text: str, level: str = "INFO") -> None:
        self._batch.events.append((self._samples, self._offset_s + plant_time_s, text, level))

    def session_opened(self, client: str, options: SessionOptions, plant_time_s: float) -> None:
        """A session on a fresh plant: it starts where the last one ended."""
        with self._lock:
            self._offset_s = self._end_s
            self._status, self._stop_reason = None, ""
            mode = f"lockstep, period {options.period_s} s" if options.lockstep else "real time"
            self._event(plant_time_s, f"session opened by {client} ({mode}, {options.features})")

    def report(self, sample: PlantSample, refused: int) -> None:
        """Keep a state report (and its status or stop-reason change, as an event)."""
        with self._lock:
            batch = self._batch
            t_s = sample.plant_time_s
            if sample.status != self._status:
                self._status = sample.status
                self._event(t_s, f"status {sample.status.name} ({int(sample.status)})")
            if sample.stop_reason != self._stop_reason:
                self._stop_reason = sample.stop_reason
                if sample.stop_reason:
                    self._event(t_s, f"robot stopped: {sample.stop_reason}", "WARN")
            batch.offsets_s.append(self._offset_s)
            batch.reports.append(sample)
            batch.refused.append(refused)
            self._end_s = max(self._end_s, self._offset_s + t_s)
            now = time.monotonic()
            if now - self._handed_s >= self._batch_s or len(batch.reports) >= self._batch_rows:
                self._hand_over(now)

    def command(self, seq: int, setpoint_mm_s: Vector3, plant_time_s: float, kind: str) -> None:
        """Keep an accepted command."""
        with self._lock:
            t_s = self._offset_s + plant_time_s
            self._batch.commands.append((self._samples, t_s, seq, setpoint_mm_s, kind))

    def refused(self, seq: int, why: str, plant_time_s: float) -> None:
        """Keep a refused command (an event)."""
        with self._lock:
            self._event(plant_time_s, f"command {seq} refused: {why}", "WARN")

    def session_closed(self, client: str, plant_time_s: float) -> None:
        """The session ended: its events go to the child now."""
        with self._lock:
            self._end_s = max(self._end_s, self._offset_s + plant_time_s)
            self._event(plant_time_s, f"session of {client} closed; robot stopped")
            self._hand_over(time.monotonic())

    def _hand_over(self, now_s: float) -> None:
        batch = self._batch
        if batch.reports or batch.commands or batch.events:
            self._work.call("record", batch)
            self._batch = PlantBatch(self._samples)
        self._handed_s = now_s

    def close(self) -> None:
        """Hand over the rest, wait for the child to record it, flush and close the file
        (idempotent)."""
        with self._lock:
            self._hand_over(time.monotonic())
        self._result = self._work.close()  # (a second close: the same result)

    def __enter__(self) -> PlantRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
