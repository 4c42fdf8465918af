"""The render process: the frame of a snapshot, drawn in a child, is the plant's own."""

from __future__ import annotations

import threading

from numpy.testing import assert_array_equal

from hil_bench.plant import Plant, PlantConfig
from hil_bench.plant.render_process import RenderProcess
from hil_bench.plant.targets import StaticTarget
from hil_bench.types import FrameU8

WAIT_S = 60.0  # a bound on a child's frame, never waited out when it works


class _Frames:
    """Collects (capture time, frame) from the receiver thread."""

    def __init__(self) -> None:
        self.got: list[tuple[float, FrameU8]] = []
        self._cv = threading.Condition()
        #: cleared: the receiver thread is held in the callback, so the child stays busy
        self.flowing = threading.Event()
        self.flowing.set()

    def __call__(self, capture_s: float, frame: FrameU8) -> None:
        assert self.flowing.wait(WAIT_S)
        with self._cv:
            self.got.append((capture_s, frame.copy()))  # (a view valid during the call)
            self._cv.notify_all()

    def wait_for(self, n: int) -> None:
        with self._cv:
            assert self._cv.wait_for(lambda: len(self.got) >= n, WAIT_S)


def _config() -> PlantConfig:
    return PlantConfig(target=StaticTarget((60.0, -40.0)), render_mode="rendered", seed=3)


def test_the_child_draws_exactly_what_the_plant_would_at_the_snapshot() -> None:
    config = _config()
    plant = Plant(config)
    frames = _Frames()
    try:
        with RenderProcess(config, frames) as renderer:
            plant.reset_hand_px([-80.0, 50.0])
            for _ in range(3):
                plant.apply_velocity((40.0, -25.0, 0.0), 0.02)
            snapshot = plant.snapshot()
            expected = plant.render_frame()
            renderer.submit(snapshot, keep=True)
            frames.wait_for(1)
        capture_s, frame = frames.got[0]
        assert capture_s == snapshot.time_s == plant.time_s
        assert frame.shape == expected.shape
        assert_array_equal(frame, expected)  # the same scene, renderer and joints
        assert frame.std() > 0.0  # not a blank picture
    finally:
        plant.close()


def test_the_frame_handed_over_is_read_only_and_its_file_is_gone() -> None:
    import glob

    config = _config()
    plant = Plant(config)
    seen: list[bool] = []
    done = threading.Event()

    def keep(capture_s: float, frame: FrameU8) -> None:
        seen.append(frame.flags.writeable)
        done.set()

    try:
        before = set(glob.glob("/dev/shm/hil-bench-frame-*"))
        with RenderProcess(config, keep) as renderer:
            assert set(glob.glob("/dev/shm/hil-bench-frame-*")) == before  # unlinked at start
            renderer.submit(plant.snapshot(), keep=True)
            assert done.wait(WAIT_S)
        assert seen == [False]
    finally:
        plant.close()


def test_kept_requests_are_all_drawn_and_periodic_ones_give_way_to_newer() -> None:
    config = _config()
    plant = Plant(config)
    frames = _Frames()
    try:
        with RenderProcess(config, frames) as renderer:
            snapshots = []
            for _ in range(7):
                plant.apply_velocity((30.0, 0.0, 0.0), 0.02)
                snapshots.append(plant.snapshot())
            frames.flowing.clear()  # the first frame is held until every request is in
            renderer.submit(snapshots[0], keep=True)  # the child starts on this one
            for snapshot in snapshots[1:5]:
                renderer.submit(snapshot)  # periodic: each replaces the last not started
            renderer.submit(snapshots[5], keep=True)
            renderer.submit(snapshots[6])  # replaces 4, which waits before the kept 5
            frames.flowing.set()
            frames.wait_for(3)
            times = [t for t, _ in frames.got]
            assert renderer.replaced == 4
            assert renderer.errors == 0
        assert times == [snapshots[0].time_s, snapshots[5].time_s, snapshots[6].time_s]
    finally:
        plant.close()


def test_a_closed_renderer_drops_requests_and_counts_them() -> None:
    config = _config()
    plant = Plant(config)
    try:
        renderer = RenderProcess(config, lambda t, f: None)
        renderer.close()
        assert not renderer.alive
        renderer.submit(plant.snapshot(), keep=True)
        assert renderer.errors == 1
        renderer.close()  # idempotent
    finally:
        plant.close()


def test_a_child_that_dies_is_reported_once_and_later_requests_are_counted() -> None:
    config = _config()
    plant = Plant(config)
    said: list[str] = []
    ended = threading.Event()

    def on_failure(why: str) -> None:
        said.append(why)
        ended.set()

    try:
        renderer = RenderProcess(config, lambda t, f: None, on_failure)
        renderer._process.kill()  # the child dies unasked
        assert ended.wait(WAIT_S)
        assert not renderer.alive
        renderer.submit(plant.snapshot(), keep=True)
        assert renderer.errors >= 1
        renderer.close()
        assert len(said) == 1
        assert "the render process ended (exit code -9)" in said[0]
    finally:
        plant.close()
