"""Recordings: ``run``'s ``--record``, ``--view`` and ``--save-frames``, and ``hil-bench view``.

See docs/viewing.md. rerun-sdk is the optional ``view`` extra: without it ``--record``,
``--view`` and ``hil-bench view`` are refused in one line with the install command.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from hil_bench.runner.recording import TickRecorder
    from hil_bench.scenarios.schema import Scenario

    from .options import Subcommands

__all__ = ["add_record_options", "add_view", "driver_options", "finish_recorder", "run_recorder"]


def add_record_options(parser: argparse.ArgumentParser) -> None:
    """``--record [FILE.rrd]``, ``--view``, ``--save-frames``."""
    parser.add_argument(
        "--record",
        nargs="?",
        const="",
        metavar="FILE.rrd",
        help="write a rerun recording (default RUN_DIR/recording.rrd); needs the view extra",
    )
    parser.add_argument(
        "--view",
        action="store_true",
        help="stream the run to a rerun viewer as it goes (needs a display and the view extra)",
    )
    parser.add_argument(
        "--save-frames",
        action="store_true",
        help="keep the camera frames in RUN_DIR/frames/ as JPEG (rendered runs) for hil-bench view",
    )


def _wants_frames(args: argparse.Namespace) -> bool:
    return bool(args.record is not None or args.view or args.save_frames)


def run_recorder(args: argparse.Namespace, scenario: Scenario) -> TickRecorder | None:
    """The run's recorder from its options, or None; refuses (one line) before any run."""
    if not _wants_frames(args):
        return None
    from hil_bench.errors import ConfigError
    from hil_bench.runner.recording import (
        RecordingScene,
        TickRecorder,
        require_record_file,
        require_rerun,
        require_viewer_display,
    )

    if args.record is not None:
        require_rerun("--record")
        if args.record:
            require_record_file(
                args.record,
                "for the run folder's recording.rrd, give --record after the scenario, or last",
            )
    if args.view:
        require_rerun("--view")
        require_viewer_display()
    if args.save_frames and scenario.run.mode != "rendered" and _is_sim(scenario):
        raise ConfigError(
            "--save-frames: an analytic sim run has no frames; add --render (docs/viewing.md)"
        )
    return TickRecorder(
        RecordingScene.of(scenario),
        record_path=args.record,
        view=args.view,
        save_frames=args.save_frames,
        frames_for_recording=_frames_for_recording(args, scenario),
    )


def _is_sim(scenario: Scenario) -> bool:
    from drivers.uri import split_scheme

    return split_scheme(scenario.run.driver)[0] == "sim"


def _frames_for_recording(args: argparse.Namespace, scenario: Scenario) -> bool:
    """A rendered sim run detects in the plant and hands on no frame unless asked to."""
    return _wants_frames(args) and scenario.run.mode == "rendered" and _is_sim(scenario)


def driver_options(args: argparse.Namespace, scenario: Scenario) -> dict[str, Any] | None:
    """The driver's options: ``gui``; a rendered sim run that records also hands on its
    frames (``deliver_frames``: each frame is rendered once more for the recording)."""
    options: dict[str, Any] = {}
    if args.gui:
        options["gui"] = True
    if _frames_for_recording(args, scenario):
        options["deliver_frames"] = True
    return options or None


def finish_recorder(recorder: TickRecorder | None, run_dir: Path | None) -> bool:
    """Close the recorder (with the run's events from ``run_dir``'s meta.json) and say
    what it wrote; False when the recording stopped early."""
    if recorder is None:
        return True
    from hil_bench.errors import HilBenchError
    from hil_bench.telemetry import read_run_meta

    meta = None
    if run_dir is not None:
        try:
            meta = read_run_meta(run_dir)
        except (HilBenchError, OSError):
            meta = None
    try:
        recorder.close(meta)
    except Exception as exc:  # (rerun's flush or disconnect): the run itself is done
        print(
            f"hil-bench: error: the recording could not be closed: {type(exc).__name__}: {exc}",
            file=sys.stderr,
        )
        return False
    if recorder.path is not None:
        print(f"recording: {recorder.path} (open it with: rerun {recorder.path})")
    if recorder.frames_saved:
        print(f"frames: {recorder.frames_saved} in {run_dir}/frames")
    if recorder.failure is not None:
        print(f"hil-bench: error: the recording stopped early: {recorder.failure}", file=sys.stderr)
        return False
    return True


def _cmd_view(args: argparse.Namespace) -> int:
    from hil_bench.runner.view import record_run_dir

    result = record_run_dir(args.run_dir, args.out)
    print(
        f"recording: {result.path}: {result.samples} samples, {result.frames} frames "
        f"(open it with: rerun {result.path})"
    )
    return 0


def add_view(sub: Subcommands) -> None:
    """``hil-bench view RUN_DIR [--out FILE.rrd]``."""
    view = sub.add_parser(
        "view", help="write a rerun recording of a finished or killed run from its log"
    )
    view.add_argument("run_dir", help="a run's output folder (run.csv and meta.json)")
    view.add_argument("--out", metavar="FILE.rrd", help="where (default RUN_DIR/replay.rrd)")
    view.set_defaults(func=_cmd_view)
