"""A run's recording, made off the loop's critical path: a rerun recording, saved frames.

:class:`TickRecorder` is the hook :func:`~hil_bench.runner.run.run_scenario` hands each
tick to (its ``recorder``). Per tick it only appends the log row and the observation
to a list; every :data:`BATCH_S` of wall time (or :data:`BATCH_ROWS` rows) it hands
the list to its :class:`TickWork`, which encodes the frames (JPEG) and sends the batch
as columns to rerun (:mod:`.rerun_sink`) and/or writes the frames into the run folder
(``frames/NNNNNN.jpg``, numbered by the row of ``run.csv``).

Where the work runs depends on the loop (:mod:`.work_process`). A real-time run's
runs in a child process: converting a batch takes 7-10 ms of Python, which on a thread
would hold the GIL that a tick waking meanwhile needs; the loop only queues the batch
(a sender thread pickles it to the child), never waits for the recording, and a
recording that fails stops and says why at :meth:`TickRecorder.close`. A lockstep
loop, which never waits for anything, records each batch itself as it hands it over
(a child would only add the pickling, and on two cores it takes turns with the loop
anyway). The run log is the same with or without a recording
(``tests/runner/test_recording.py``); only the timing columns differ.

rerun (the optional ``view`` extra, ``docs/viewing.md``) is imported only by
:mod:`.rerun_sink` and :mod:`.rerun_layout`; this module checks that it is there
without importing it, so a run without a recording never loads it.
"""

from __future__ import annotations

import contextlib
import dataclasses
import importlib.util
import os
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final, Protocol

import cv2
import numpy as np

from hil_bench.errors import ConfigError
from hil_bench.plant.display import require_display
from hil_bench.runner.work_process import LocalWork, WorkProcess, WorkResult, WorkRunner
from hil_bench.scenarios.schema import Scenario
from hil_bench.types import FrameU8
from hil_bench.vision.camera import CameraModel
from robots import RobotDescription, described_robot

if TYPE_CHECKING:
    from drivers.types import Observation
    from hil_bench.runner.rerun_sink import RerunSink
    from hil_bench.runtime.loop import DetectFn, Tick, TickOutcome
    from hil_bench.telemetry import Cell

__all__ = [
    "BATCH_ROWS",
    "BATCH_S",
    "FRAMES_DIRNAME",
    "IMAGE_ENTITY",
    "IMAGE_POINT_NAMES",
    "RECORDING_FILENAME",
    "SIGNAL_SUFFIXES",
    "VIEW_INSTALL",
    "RecordingScene",
    "RunRecorder",
    "TickRecorder",
    "TickWork",
    "column_entity",
    "encode_jpeg",
    "frame_path",
    "require_record_file",
    "require_rerun",
    "require_viewer_display",
]

VIEW_INSTALL: Final = '.venv/bin/pip install -e ".[view]"'
"""The install command of the optional viewer extra (rerun-sdk, Python >= 3.11)."""

RECORDING_FILENAME: Final = "recording.rrd"
"""The recording's default file name in the run folder (``--record`` without a file)."""

IMAGE_ENTITY: Final = "world/camera/image"
"""The recording's camera image (the pinhole, the frames); its points are below it."""

IMAGE_POINT_NAMES: Final = ("hand", "target", "hand_true", "target_true")
"""The image points under :data:`IMAGE_ENTITY`: measured and true hand and target."""

FRAMES_DIRNAME: Final = "frames"
"""The folder of saved frames in a run folder (``--save-frames``)."""

BATCH_S: Final = 0.25
"""Wall time, s, the recorder collects ticks before it hands them to its thread."""

BATCH_ROWS: Final = 4096
"""The most ticks the recorder collects before it hands them over."""

JPEG_QUALITY: Final = 90
"""JPEG quality (0-100) of the recorded and saved frames."""

SIGNAL_SUFFIXES: Final = ("_px", "_px_s", "_mm_s", "_px_per_mm", "_mm", "_rad", "_m")
"""A run-log column whose name ends in one of these is a signal (``signals/``): image
positions, controls, observer states, Jacobians, the hand's position and the joints;
the rest (seconds, counts, sequence
numbers) is the loop's timing and the link's bookkeeping (``timing/``)."""

TIMELINE_COLUMNS: Final = ("sample", "t_s")
"""Columns that are timelines (``sample``) or redundant with one (``t_s``), not series."""


def column_entity(column: str) -> str:
    """The entity path of a run-log column's series: ``signals/<column>`` or ``timing/<column>``."""
    return f"{'signals' if column.endswith(SIGNAL_SUFFIXES) else 'timing'}/{column}"


def frame_path(run_dir: Path, row: int) -> Path:
    """Where ``--save-frames`` keeps the frame of run-log row ``row`` (0 = first data row)."""
    return run_dir / FRAMES_DIRNAME / f"{row:06d}.jpg"


def require_rerun(option: str) -> None:
    """Raise :class:`ConfigError` (one line, the install command) unless rerun-sdk is installed."""
    if importlib.util.find_spec("rerun") is None:
        raise ConfigError(
            f"{option} needs the optional viewer package rerun-sdk (Python >= 3.11), "
            f"not installed here; install it with: {VIEW_INSTALL}"
        )


def require_record_file(path: str, hint: str = "") -> None:
    """Raise :class:`ConfigError` (one line) unless ``path`` names a ``.rrd`` file in a folder
    that exists (the file of ``--record FILE.rrd``); ``hint`` is added to the first."""
    if not path.endswith(".rrd"):
        more = f" ({hint})" if hint else ""
        raise ConfigError(f"--record {path}: a recording's file name ends in .rrd{more}")
    if not Path(path).resolve().parent.is_dir():
        raise ConfigError(f"--record {path}: its folder does not exist")


def require_viewer_display() -> None:
    """Raise :class:`ConfigError`, as ``--gui`` does, unless a display for a viewer answers."""
    require_display(
        "--view",
        "run with --record FILE.rrd instead and open the file where there is one (docs/viewing.md)",
        "run with --record FILE.rrd instead",
    )


def encode_jpeg(frame: FrameU8) -> bytes:
    """A frame ``(H, W, 3)`` uint8 RGB as JPEG bytes (quality :data:`JPEG_QUALITY`)."""
    ok, data = cv2.imencode(
        ".jpg", cv2.cvtColor(frame, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY]
    )
    if not ok:
        raise ConfigError(f"a frame of shape {frame.shape} could not be encoded as JPEG")
    return bytes(np.asarray(data).tobytes())


@dataclass(frozen=True)
class RecordingScene:
    """What a recording shows that does not change over a run.

    Attributes:
        name: the scenario's name (the recording's name).
        camera: the plant's camera (pose, intrinsics): the frustum and the image's size.
        robot: the robot's description (its URDF), or None where it has none.
    """

    name: str
    camera: CameraModel
    robot: RobotDescription | None

    @classmethod
    def of(cls, scenario: Scenario) -> RecordingScene:
        """The scene of ``scenario``'s plant half."""
        robot = described_robot(scenario.plant.robot)
        return cls(scenario.name, scenario.plant.camera_model(), robot)


class RunRecorder(Protocol):
    """What :func:`~hil_bench.runner.run.run_scenario` calls on its ``recorder``."""

    def open(self, run_dir: Path, *, lockstep: bool = False) -> dict[str, Any]:
        """Start recording the run in ``run_dir`` (a lockstep run's if ``lockstep``); what
        to add to meta.json's ``recording``."""
        ...

    def tick(self, outcome: TickOutcome, row: Mapping[str, Cell]) -> None:
        """Take one tick (its outcome and its log row); never blocks, never raises."""
        ...

    def detect_stage(self, detect: DetectFn) -> DetectFn:
        """The loop's detect stage, as the recording needs it."""
        ...

    def stopped(self, reason: str, message: str) -> None:
        """The supervisor stopped the run (``reason``, ``message``) at the last tick taken."""
        ...

    def loop_ended(self) -> None:
        """The loop took its last tick (the run's end, its summary and figures, follow)."""
        ...


@dataclass
class TickBatch:
    """Ticks handed to the worker together (what the recording needs of each, no more:
    the loop's observations are not kept, so a long batch holds no tracked objects).

    Attributes:
        first_row: the run-log row of the first tick (0 = first data row).
        rows: the ticks' log rows (the robot's hand and joints are among their columns).
        images: the ticks' frames (H, W, 3) uint8, or None.
        frames: ``(row, JPEG bytes)`` of the ticks that carried a frame (the worker fills it).
        stop: the supervisor's ``(reason, message)`` where it stopped the run at the
            batch's last tick, else None.
    """

    first_row: int
    rows: list[Mapping[str, Cell]]
    images: list[FrameU8 | None]
    frames: list[tuple[int, bytes]] = field(default_factory=list)
    stop: tuple[str, str] | None = None


class TickWork:
    """What a recording does with its batches, where it runs (:mod:`.work_process`): this
    process for a lockstep run, a child process for a real-time one.

    Args:
        scene: the static scene (camera, robot).
        path: write a rerun recording to this ``.rrd`` file (None: no file).
        view: also stream it to a viewer (spawned, or the one on rerun's port).
        frames_of: the run folder whose ``frames/`` (made) gets each frame (``--save-frames``),
            or None.

    Raises:
        ConfigError: the recording could not be opened (one line: why).
    """

    def __init__(
        self, scene: RecordingScene, path: str | None, view: bool, frames_of: str | None
    ) -> None:
        self._sink: RerunSink | None = None
        if path is not None or view:
            from hil_bench.runner.rerun_sink import open_sink

            self._sink = open_sink(scene, path=None if path is None else Path(path), view=view)
        self._frames_of = None if frames_of is None else Path(frames_of)
        self._last_sample: int | None = None
        self._frames_saved = 0

    def record(self, batch: TickBatch) -> None:
        """Encode the batch's frames, save them, send the batch (and its stop) to rerun."""
        if self._sink is not None or self._frames_of is not None:
            batch.frames = [
                (batch.first_row + k, encode_jpeg(image))
                for k, image in enumerate(batch.images)
                if image is not None
            ]
        if self._frames_of is not None:
            for row, data in batch.frames:
                path = frame_path(self._frames_of, row)
                tmp = path.with_suffix(".tmp")
                tmp.write_bytes(data)
                os.replace(tmp, path)  # a killed run leaves whole frames only
                self._frames_saved += 1
        sample = batch.rows[-1].get("sample") if batch.rows else None
        if isinstance(sample, int):
            self._last_sample = sample
        if self._sink is not None:
            self._sink.send_ticks(batch)
            if batch.stop is not None:
                self._sink.send_stop(*batch.stop, self._last_sample)

    def start_flush(self) -> None:
        """Start rerun's flush without waiting for it (one that cannot start fails again
        at the close, which says why)."""
        if self._sink is not None:
            with contextlib.suppress(Exception):
                self._sink.start_flush()

    def close(
        self,
        failure: str | None,
        meta: Mapping[str, Any] | None = None,
        supervisor: bool = True,
    ) -> WorkResult:
        """Log the run's events from ``meta`` (meta.json: the supervisor's stop unless
        ``supervisor`` is False, the verdicts) unless the recording failed, then flush and
        close the recording."""
        sink, self._sink = self._sink, None
        if sink is not None:
            try:
                if meta is not None and failure is None:
                    sink.send_events(meta, self._last_sample, supervisor=supervisor)
            finally:
                sink.close()
        return WorkResult(failure, {"frames_saved": self._frames_saved})


class TickRecorder:
    """The run's recording hook: a rerun recording and/or the frames, made off the loop.

    Args:
        scene: the static scene (camera, robot).
        record_path: write a rerun recording to this file; ``""``: the run folder's
            :data:`RECORDING_FILENAME`; None: no file.
        view: also stream the recording to a viewer (spawned, or the one on the port).
        save_frames: keep each frame in the run folder (``frames/NNNNNN.jpg``).
        frames_for_recording: the driver hands on frames for the recording alone (a
            rendered sim run's ``deliver_frames``): :meth:`detect_stage` keeps them off
            the loop, so the loop sees what it would see unrecorded.
        batch_s: wall time, s, between hand-overs to the work.
        batch_rows: the most ticks per hand-over.

    ``--record`` and ``--view`` need rerun (:func:`require_rerun`); ``--save-frames``
    does not. The work (its stream, blueprint and static scene) is made in :meth:`open`,
    before the loop starts. Use as a context manager, or call :meth:`close`.
    """

    def __init__(
        self,
        scene: RecordingScene,
        *,
        record_path: str | Path | None = None,
        view: bool = False,
        save_frames: bool = False,
        frames_for_recording: bool = False,
        batch_s: float = BATCH_S,
        batch_rows: int = BATCH_ROWS,
    ) -> None:
        if record_path is not None or view:
            require_rerun("--view" if view and record_path is None else "--record")
        self.scene = scene
        self._record_path = None if record_path is None else str(record_path)
        self._view = view
        self._save_frames = save_frames
        self._strip_frames = frames_for_recording
        self._frame: FrameU8 | None = None  # the frame detect_stage took off this tick
        self._batch_s = batch_s
        self._batch_rows = batch_rows
        self._new_batch(0)
        self._handed_s = time.monotonic()
        self._work: WorkRunner | None = None
        self._result: WorkResult | None = None
        self._stop_sent = False
        #: the recording file, once open
        self.path: Path | None = None

    def _new_batch(self, first_row: int) -> None:
        self._batch = TickBatch(first_row, [], [])

    # ----- the hook ---------------------------------------------------------------
    def open(self, run_dir: Path, *, lockstep: bool = False) -> dict[str, Any]:
        """Open the recording (the file, the viewer, the frames' folder) and its work;
        what meta.json records.

        ``lockstep``: record each batch on the loop's thread as it is handed over
        (:class:`~.work_process.LocalWork`); else in a child process
        (:class:`~.work_process.WorkProcess`, about 1.5 s to start here). Either way
        the stream, the blueprint and the static scene are made here, before the loop
        starts.

        Raises:
            ConfigError: the recording could not be opened (one line: why).
        """
        info: dict[str, Any] = {}
        if self._record_path is not None:
            self.path = Path(self._record_path or run_dir / RECORDING_FILENAME)
            info["rrd"] = str(self.path)
        if self._save_frames:
            (run_dir / FRAMES_DIRNAME).mkdir(exist_ok=True)
            info["frames"] = FRAMES_DIRNAME
        kwargs: dict[str, Any] = {
            "scene": self.scene,
            "path": None if self.path is None else str(self.path),
            "view": self._view,
            "frames_of": str(run_dir) if self._save_frames else None,
        }
        if lockstep:
            self._work = LocalWork(TickWork(**kwargs))
        else:
            self._work = WorkProcess(TickWork, kwargs, name="hil-bench-recorder")
        self._handed_s = time.monotonic()  # (the first batch's wall time starts now)
        info["made_in"] = "the loop's thread" if lockstep else "a child process"
        return info

    @property
    def failure(self) -> str | None:
        """Why the recording stopped early, or None (known at :meth:`close`)."""
        return None if self._result is None else self._result.failure

    @property
    def frames_saved(self) -> int:
        """Frames written into the run folder (known at :meth:`close`)."""
        return 0 if self._result is None else self._result.counts.get("frames_saved", 0)

    def detect_stage(self, detect: DetectFn) -> DetectFn:
        """``detect``, or where the frames are for the recording alone, a stage that keeps
        each frame here and hands ``detect`` the observation without it."""
        if not self._strip_frames:
            return detect

        def stage(obs: Observation, tick: Tick) -> Observation:
            frame = self._frame = obs.frame
            return detect(obs if frame is None else dataclasses.replace(obs, frame=None), tick)

        return stage

    def tick(self, outcome: TickOutcome, row: Mapping[str, Cell]) -> None:
        """Keep the tick; hand the kept ones over every ``batch_s`` or ``batch_rows``."""
        obs = outcome.observation
        batch = self._batch
        batch.rows.append(row)
        if self._strip_frames:
            batch.images.append(self._frame)
            self._frame = None
        else:
            batch.images.append(obs.frame)
        now = time.monotonic()
        if now - self._handed_s >= self._batch_s or len(batch.rows) >= self._batch_rows:
            self._hand_over(now)

    def _hand_over(self, now_s: float) -> None:
        batch = self._batch
        if batch.rows and self._work is not None:
            self._work.call("record", batch)
            self._new_batch(batch.first_row + len(batch.rows))
        self._handed_s = now_s

    def stopped(self, reason: str, message: str) -> None:
        """The supervisor stopped the run at the last tick taken: hand the ticks over now and
        log its stop at that tick (``events``) as it happens, not only at :meth:`close`
        (which logs it, from meta.json, where no tick was taken since the last hand-over)."""
        if not self._batch.rows:
            return
        self._batch.stop = (reason, message)
        self._stop_sent = True
        self._hand_over(time.monotonic())

    def loop_ended(self) -> None:
        """The loop is done: hand over its last ticks and start rerun's flush without
        waiting for it, so rerun writes the file while the run's end (summary, verdicts,
        figures) runs; :meth:`close` then has less to do. (A lockstep run records them
        here, on this thread, as every lockstep batch; a real-time one queues them.)"""
        if self._work is not None:
            self._hand_over(time.monotonic())
            self._work.call("start_flush")

    def close(self, meta: Mapping[str, Any] | None = None) -> None:
        """Hand over the last ticks, wait for the work, log the run's events from ``meta``
        (meta.json: the supervisor's stop, the verdicts) and close the recording."""
        work = self._work
        if work is None or self._result is not None:
            return
        self._hand_over(time.monotonic())
        self._result = work.close(meta, not self._stop_sent)

    def __enter__(self) -> TickRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
