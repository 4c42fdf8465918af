"""``hil-bench view RUN_DIR``: a rerun recording rebuilt from a finished (or killed) run.

It reads the run's ``run.csv`` (a last line cut short by a kill is dropped) and its
``meta.json`` (the scenario: camera and robot; the stop and the verdicts), and writes
the same entities as a live ``--record`` (:mod:`.rerun_sink`): every column's series,
the image points, the target on the work plane, and the frames where the run kept
them (``--save-frames``: ``frames/NNNNNN.jpg``), and the robot: its URDF moved by the
log's joint columns (``q_<joint>_rad``, ``q_<joint>_m``) and the hand at ``hand_*_mm``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from hil_bench.errors import ConfigError
from hil_bench.runner.recording import (
    FRAMES_DIRNAME,
    RecordingScene,
    frame_path,
    require_rerun,
)
from hil_bench.runner.summarize import load_run_dir
from hil_bench.telemetry import RUN_LOG_FILENAME, read_run_log

__all__ = ["REPLAY_FILENAME", "ViewResult", "record_run_dir"]

REPLAY_FILENAME = "replay.rrd"
"""The rebuilt recording's default name in the run folder."""


@dataclass(frozen=True)
class ViewResult:
    """What ``hil-bench view`` wrote.

    Attributes:
        path: the recording.
        samples: the run log's rows recorded.
        frames: the saved frames recorded.
    """

    path: Path
    samples: int
    frames: int


def record_run_dir(run_dir: str | Path, out: str | Path | None = None) -> ViewResult:
    """Write a rerun recording of the run in ``run_dir`` to ``out`` (default
    ``run_dir/replay.rrd``).

    Raises:
        ConfigError: rerun-sdk is not installed, ``run_dir`` is not a run folder, or
            ``out``'s folder does not exist.
    """
    require_rerun("hil-bench view")
    folder = Path(run_dir)
    scenario, meta = load_run_dir(folder)
    path = Path(out) if out is not None else folder / REPLAY_FILENAME
    if not path.parent.is_dir():
        raise ConfigError(f"--out {path}: folder {path.parent} does not exist")
    columns = read_run_log(folder / RUN_LOG_FILENAME)
    n = len(columns["sample"]) if "sample" in columns else 0
    from hil_bench.runner.rerun_sink import RerunSink

    sink = RerunSink(RecordingScene.of(scenario), path=path, view=False)
    frames = 0
    try:
        if n:
            sink.send_log(columns)
            saved = (folder / FRAMES_DIRNAME).glob("*.jpg")
            rows = sorted(int(p.stem) for p in saved if p.stem.isdigit() and int(p.stem) < n)
            for start in range(0, len(rows), 256):  # a few MB at a time
                chunk = rows[start : start + 256]
                blobs = [frame_path(folder, row).read_bytes() for row in chunk]
                sink.send_frames(chunk, blobs, columns)
            frames = len(rows)
        sink.send_events(meta, int(columns["sample"][-1]) if n else None)
    finally:
        sink.close()
    return ViewResult(path, n, frames)
