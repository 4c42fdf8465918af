"""Recordings of a run (``--record``, ``--save-frames``) and ``hil-bench view``, read back
with rerun's own reader; and the refusals without rerun-sdk or without a display."""

from __future__ import annotations

import importlib.util
import json
import os
import re
import select
import shutil
import subprocess
import sys
import threading
from collections import defaultdict
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from drivers.types import Observation
from hil_bench.cli import main
from hil_bench.runner import recording as recording_module
from hil_bench.runner.recording import RecordingScene, TickRecorder, column_entity, frame_path
from hil_bench.runtime.loop import Tick, TickOutcome
from hil_bench.runtime.timing import TickTiming
from hil_bench.scenarios import load_scenario
from hil_bench.telemetry import RUN_LOG_FILENAME, read_run_log, read_run_meta
from tests.runner.conftest import TIMING_COLUMNS

HAS_RERUN = importlib.util.find_spec("rerun") is not None
needs_rerun = pytest.mark.skipif(
    not HAS_RERUN, reason='rerun-sdk (the "view" extra) is not installed: pip install -e ".[view]"'
)

#: a short lockstep rendered paper-static: the probe's 65 ticks and 50 of the approach
RENDERED = (
    "run",
    "paper-static",
    "--render",
    "--lockstep",
    "--set",
    "run.duration_s=1.0",
    "--set",
    "expect={}",
    "--no-figures",
    "--no-progress",
)
ROOT = Path(__file__).resolve().parents[2]
JOINTS = ("joint1_shoulder", "joint2_elbow", "joint3_quill", "joint4_roll")  # the SCARA's


def _entities(path: Path) -> dict[str, list[Any]]:
    """The recording's temporal chunks as Arrow record batches, by entity path."""
    import rerun as rr

    found: dict[str, list[Any]] = defaultdict(list)
    for chunk in rr.chunk.RrdReader(path).stream().to_chunks():
        if not chunk.is_static:
            found[chunk.entity_path].append(chunk.to_record_batch())
    return found


def _column(batches: list[Any], name: str) -> list[Any]:
    return [v for b in batches if name in b.schema.names for v in b.column(name).to_pylist()]


def _by_sample(batches: list[Any], component: str) -> tuple[np.ndarray, list[Any]]:
    """The entity's sample numbers (sorted) and its ``component`` values in that order."""
    rows = [
        (s, v)
        for b in batches
        if component in b.schema.names
        for s, v in zip(
            b.column("sample").to_pylist(), b.column(component).to_pylist(), strict=True
        )
    ]
    rows.sort(key=lambda r: r[0])
    return np.array([s for s, _ in rows], dtype=np.int64), [v for _, v in rows]


def _numbers(log: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Each series column's rows that hold a number (the rows a recording keeps)."""
    return {
        column: ~np.isnan(values.astype(np.float64))
        for column, values in log.items()
        if column not in ("sample", "t_s") and values.dtype.kind in "iuf"
    }


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A recorded run with its frames kept (``--record``, ``--save-frames``)."""
    if not HAS_RERUN:
        pytest.skip('rerun-sdk (the "view" extra) is not installed: pip install -e ".[view]"')
    out = tmp_path_factory.mktemp("recorded") / "run"
    assert main([*RENDERED, "--out", str(out), "--record", "--save-frames"]) == 0
    return out


@pytest.fixture(scope="module")
def unrecorded(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("unrecorded") / "run"
    assert main([*RENDERED, "--out", str(out)]) == 0
    return out


@needs_rerun
def test_a_recording_holds_a_series_per_logged_column_with_its_samples(recorded: Path) -> None:
    log = read_run_log(recorded / RUN_LOG_FILENAME)
    entities = _entities(recorded / "recording.rrd")
    expected = {
        f"/{column_entity(c)}": log["sample"][mask]
        for c, mask in _numbers(log).items()
        if mask.any()
    }
    series = {e for e in entities if e.startswith(("/signals/", "/timing/"))}
    assert series == set(expected)
    for entity, samples in expected.items():
        got, _ = _by_sample(entities[entity], "Scalars:scalars")
        assert_array_equal(got, np.sort(samples), err_msg=entity)
    n = len(log["sample"])
    assert n == 115  # 65 probe ticks and 50 of the approach
    frames, _ = _by_sample(entities["/world/camera/image"], "EncodedImage:blob")
    assert_array_equal(frames, log["sample"])  # a rendered frame every sample
    for entity, column in [("hand", "hand_x_px"), ("target", "ref_x_px")]:
        got, _ = _by_sample(entities[f"/world/camera/image/{entity}"], "Points2D:positions")
        assert_array_equal(got, log["sample"][~np.isnan(log[column])])
    for joint in JOINTS:
        assert len(_column(entities[f"/world/joints/{joint}"], "sample")) == n
    assert len(_column(entities["/world/hand"], "sample")) == n
    meta = read_run_meta(recorded)
    assert meta["recording"] == {
        "rrd": str(recorded / "recording.rrd"),
        "frames": "frames",
        "made_in": "the loop's thread",  # (lockstep)
    }


def test_a_recorded_run_logs_what_an_unrecorded_one_does(recorded: Path, unrecorded: Path) -> None:
    with_recording = read_run_log(recorded / RUN_LOG_FILENAME)
    without = read_run_log(unrecorded / RUN_LOG_FILENAME)
    assert list(with_recording) == list(without)
    for column in set(without) - TIMING_COLUMNS:
        assert_array_equal(with_recording[column], without[column], err_msg=column)


@needs_rerun
def test_view_of_a_run_folder_records_the_run_logs_values(recorded: Path, tmp_path: Path) -> None:
    out = tmp_path / "replay.rrd"
    assert main(["view", str(recorded), "--out", str(out)]) == 0
    log = read_run_log(recorded / RUN_LOG_FILENAME)
    entities = _entities(out)
    for column, mask in _numbers(log).items():
        if not mask.any():
            assert f"/{column_entity(column)}" not in entities
            continue
        samples, values = _by_sample(entities[f"/{column_entity(column)}"], "Scalars:scalars")
        assert_array_equal(samples, log["sample"][mask], err_msg=column)
        recorded_values = np.array([v[0] for v in values], dtype=np.float64)
        assert_allclose(recorded_values, log[column][mask].astype(np.float64), rtol=1e-15)
    frames, blobs = _by_sample(entities["/world/camera/image"], "EncodedImage:blob")
    assert_array_equal(frames, log["sample"])  # the saved frames, each at its sample
    first = bytes(blobs[0][0]) if isinstance(blobs[0][0], list) else blobs[0][0]
    assert bytes(first) == frame_path(recorded, 0).read_bytes()
    _, hand = _by_sample(entities["/world/camera/image/hand"], "Points2D:positions")
    camera = load_scenario("paper-static")[0].plant.camera_model()
    image_xy = np.array([p[0] for p in hand])  # rerun image coordinates: y down, from a corner
    # (positions are float32 in rerun: 1e-4 px is their rounding across a 582 px image)
    assert_allclose(image_xy[:, 0] - camera.width_px / 2, log["hand_x_px"], rtol=0, atol=1e-4)
    assert_allclose(camera.height_px / 2 - image_xy[:, 1], log["hand_y_px"], rtol=0, atol=1e-4)


@needs_rerun
def test_view_of_a_run_folder_moves_the_robot_as_the_live_recording_did(
    recorded: Path, tmp_path: Path
) -> None:
    out = tmp_path / "replay.rrd"
    assert main(["view", str(recorded), "--out", str(out)]) == 0
    rebuilt, live = _entities(out), _entities(recorded / "recording.rrd")
    n = len(read_run_log(recorded / RUN_LOG_FILENAME)["sample"])
    parts = [("/world/hand", "Points3D:positions")] + [
        (f"/world/joints/{joint}", component)
        for joint in JOINTS
        for component in ("Transform3D:translation", "Transform3D:quaternion")
    ]
    for entity, component in parts:
        samples, values = _by_sample(rebuilt[entity], component)
        live_samples, live_values = _by_sample(live[entity], component)
        assert len(samples) == n, entity  # the robot at every sample of the log
        assert_array_equal(samples, live_samples, err_msg=entity)
        assert values == live_values, f"{entity} {component}"


@needs_rerun
def test_view_of_a_killed_run_records_its_whole_lines(unrecorded: Path, tmp_path: Path) -> None:
    killed = tmp_path / "killed"
    shutil.copytree(unrecorded, killed)
    text = (killed / RUN_LOG_FILENAME).read_text()
    (killed / RUN_LOG_FILENAME).write_text(text[: len(text) - 40])  # the last line cut short
    meta = json.loads((killed / "meta.json").read_text())
    for key in ("stop_reason", "summary", "verdicts", "wall_s"):
        meta.pop(key, None)
    (killed / "meta.json").write_text(json.dumps(meta))
    assert main(["view", str(killed)]) == 0
    entities = _entities(killed / "replay.rrd")
    samples = _column(entities["/signals/error_px"], "sample")
    assert len(samples) == 114  # of 115: the cut line is dropped
    events = _column(entities["/events"], "TextLog:text")
    assert any("killed" in str(e) for e in events)


def test_frames_asked_for_the_recording_stay_off_the_loop_and_are_saved(tmp_path: Path) -> None:
    scenario, _ = load_scenario("paper-static")
    recorder = TickRecorder(
        RecordingScene.of(scenario), save_frames=True, frames_for_recording=True
    )
    recorder.open(tmp_path)
    seen: list[Observation] = []
    stage = recorder.detect_stage(lambda obs, tick: seen.append(obs) or obs)
    frame = np.zeros((48, 64, 3), dtype=np.uint8)
    frame[10:20, 10:20] = (255, 0, 0)
    tick = Tick(0, 0, 0.0, 0.02, 0.02)
    obs = stage(Observation(0, 0.0, (1.0, 2.0), (3.0, 4.0), frame), tick)
    assert seen[0].frame is None  # the loop sees no frame
    assert obs.frame is None
    timing = TickTiming(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0)
    recorder.tick(TickOutcome(tick, obs, None, timing), {"sample": 0, "t_s": 0.0})
    recorder.close()
    assert recorder.failure is None
    saved = cv2.imdecode(np.frombuffer(frame_path(tmp_path, 0).read_bytes(), np.uint8), 1)
    assert saved.shape == frame.shape
    assert saved[15, 15, 2] > 200  # red (BGR as OpenCV decodes it)


def _frame_tick(recorder: TickRecorder, sample: int) -> None:
    """Hand ``recorder`` one tick whose observation carries a 48 x 64 frame."""
    frame = np.zeros((48, 64, 3), dtype=np.uint8)
    tick = Tick(sample, sample, 0.02 * sample, 0.02, 0.02)
    obs = Observation(sample, 0.0, (1.0, 2.0), (3.0, 4.0), frame)
    timing = TickTiming(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0)
    recorder.tick(TickOutcome(tick, obs, None, timing), {"sample": sample, "t_s": 0.02 * sample})


@needs_rerun
def test_a_real_time_recording_is_made_in_a_child_process(tmp_path: Path) -> None:
    scenario, _ = load_scenario("paper-static")
    recorder = TickRecorder(
        RecordingScene.of(scenario), record_path=tmp_path / "r.rrd", save_frames=True
    )
    info = recorder.open(tmp_path)  # (not lockstep)
    assert info["made_in"] == "a child process"
    # no thread here converts batches: only the sender that pickles them to the child
    assert [t.name for t in threading.enumerate() if t.name.startswith("hil-bench")] == [
        "hil-bench-recorder"
    ]
    for sample in range(3):
        _frame_tick(recorder, sample)
    recorder.close({"stop_reason": "duration"})
    assert recorder.failure is None
    assert recorder.frames_saved == 3
    assert all(frame_path(tmp_path, row).exists() for row in range(3))
    entities = _entities(tmp_path / "r.rrd")
    assert sorted(_column(entities["/world/camera/image"], "sample")) == [0, 1, 2]
    events = _column(entities["/events"], "TextLog:text")
    assert any("run ended: duration" in str(e) for e in events)


_KILLED_MID_RUN = """
import os, signal, sys
from pathlib import Path
from hil_bench.scenarios import load_scenario
from hil_bench.runner.recording import RecordingScene, TickRecorder
from tests.runner.test_recording import _frame_tick

out = Path(sys.argv[1])
scenario, _ = load_scenario("paper-static")
recorder = TickRecorder(RecordingScene.of(scenario), record_path=out / "r.rrd", batch_rows=1)
recorder.open(out)  # (real time: the child records)
for sample in range(4):
    _frame_tick(recorder, sample)
recorder._work._stop_sender()  # every batch is on the pipe to the child
print(recorder._work._child.pid, flush=True)
os.kill(os.getpid(), signal.SIGKILL)
"""


@needs_rerun
def test_a_killed_real_time_run_s_recording_keeps_every_batch_sent(tmp_path: Path) -> None:
    killed = subprocess.run(
        [sys.executable, "-c", _KILLED_MID_RUN, str(tmp_path)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert killed.returncode == -9
    # the orphaned child sees its requests end and closes the file: wait for it to exit
    try:
        child = os.pidfd_open(int(killed.stdout))
    except ProcessLookupError:  # already gone
        pass
    else:
        try:
            assert select.select([child], [], [], 60.0)[0], "the recording process did not end"
        finally:
            os.close(child)
    entities = _entities(tmp_path / "r.rrd")
    assert sorted(_column(entities["/world/camera/image"], "sample")) == [0, 1, 2, 3]


def test_a_lockstep_recording_records_each_batch_on_the_loop_s_thread(tmp_path: Path) -> None:
    scenario, _ = load_scenario("paper-static")
    recorder = TickRecorder(RecordingScene.of(scenario), save_frames=True, batch_rows=2)
    recorder.open(tmp_path, lockstep=True)
    _frame_tick(recorder, 0)
    assert not frame_path(tmp_path, 0).exists()  # kept until the batch is full
    _frame_tick(recorder, 1)
    # recorded as the tick returned, by this thread: no thread of the recorder's runs
    assert frame_path(tmp_path, 0).exists()
    assert frame_path(tmp_path, 1).exists()
    assert not any(t.name == "hil-bench-recorder" for t in threading.enumerate())
    _frame_tick(recorder, 2)
    recorder.close()
    assert frame_path(tmp_path, 2).exists()
    assert recorder.failure is None


def test_a_lockstep_recording_that_fails_stops_and_says_why_without_failing_the_loop(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    scenario, _ = load_scenario("paper-static")
    recorder = TickRecorder(RecordingScene.of(scenario), save_frames=True, batch_rows=1)
    recorder.open(tmp_path, lockstep=True)
    monkeypatch.setattr(recording_module, "encode_jpeg", lambda image: 1 / 0)
    _frame_tick(recorder, 0)  # (does not raise)
    monkeypatch.undo()
    _frame_tick(recorder, 1)  # dropped: the recording stopped at the failure
    recorder.close()
    assert recorder.failure == "ZeroDivisionError: division by zero"
    assert not frame_path(tmp_path, 1).exists()


@pytest.mark.parametrize(
    "argv",
    [
        [*RENDERED, "--record"],
        [*RENDERED, "--view"],
        ["view", "runs/none"],
    ],
    ids=["record", "view", "view-command"],
)
def test_without_rerun_a_recording_is_refused_in_one_line_with_the_install_command(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    argv: list[str],
) -> None:
    find_spec = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util,
        "find_spec",
        lambda name, *a: None if name == "rerun" else find_spec(name, *a),
    )
    out = tmp_path / "never"
    args = [*argv, "--out", str(out)] if argv[0] == "run" else argv
    assert main(args) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1
    assert "Traceback" not in err
    assert "needs the optional viewer package rerun-sdk" in err
    assert 'pip install -e ".[view]"' in err
    assert not out.exists()


@needs_rerun
def test_view_without_a_display_is_refused_in_one_line_as_gui_is(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    out = tmp_path / "never"
    assert main([*RENDERED, "--view", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1
    assert re.match(r"hil-bench: error: --view needs a display, and DISPLAY is not set here", err)
    assert not out.exists()


def test_only_the_rerun_modules_import_rerun() -> None:
    pattern = re.compile(r"^\s*(import rerun\b|from rerun\b)", re.MULTILINE)
    importers = {
        str(p.relative_to(ROOT))
        for package in ("hil_bench", "drivers", "robots")
        for p in (ROOT / package).rglob("*.py")
        if pattern.search(p.read_text(encoding="utf-8"))
    }
    assert importers == {"hil_bench/runner/rerun_sink.py", "hil_bench/runner/rerun_layout.py"}


def test_a_run_without_a_recording_never_loads_rerun(tmp_path: Path) -> None:
    code = (
        "import sys; from hil_bench.cli import main; "
        f"code = main(['run', '--set', 'run.duration_s=0.2', '--set', 'expect={{}}', "
        f"'--no-figures', '--no-progress', '--out', {str(tmp_path / 'run')!r}]); "
        "print('rerun loaded' if 'rerun' in sys.modules else 'rerun not loaded'); sys.exit(code)"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=60
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().endswith("rerun not loaded")


@needs_rerun
def test_joint_motion_is_the_transform_rerun_computes_for_each_joint() -> None:
    import rerun as rr

    from hil_bench.runner.rerun_arrow import joint_motion
    from robots import robot_description

    tree = rr.urdf.UrdfTree.from_file_path(robot_description("scara_604s").urdf_path)
    values = [-1.2, -0.3, 0.0, 0.05, 0.7]
    for joint in tree.joints():
        translations, rotations = joint_motion(joint, values)
        for k, value in enumerate(values):
            expected = joint.compute_transform(value, clamp=False)
            assert_allclose(
                translations[k], expected.translation.as_arrow_array().to_pylist()[0], atol=1e-6
            )
            quaternion = expected.quaternion.as_arrow_array().to_pylist()[0]
            # q and -q are the same turn
            sign = 1.0 if np.dot(rotations[k], quaternion) >= 0 else -1.0
            assert_allclose(sign * rotations[k], quaternion, atol=1e-6, err_msg=joint.name)
