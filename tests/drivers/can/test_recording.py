"""The bus log survives its writer being killed: flushed at least every 0.5 s,
read back up to the last whole container."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import can
import pytest

from drivers.can.recording import FLUSH_INTERVAL_S, BusRecorder, read_bus_log
from hil_bench.errors import ConfigError
from hil_bench.runner import run_scenario
from hil_bench.scenarios import load_scenario

START_S = 1_797_000_000.0  # a wall-clock time in 2026, s since the epoch


def _frame(i: int) -> can.Message:
    return can.Message(
        timestamp=START_S + i * 0.016, arbitration_id=0x100 + i % 7, data=bytes([i % 256] * 8)
    )


@pytest.mark.parametrize("suffix", [".blf", ".asc"])
def test_frames_flushed_are_readable_before_the_log_is_closed(tmp_path: Path, suffix: str) -> None:
    path = tmp_path / f"bus{suffix}"
    recorder = BusRecorder(path, flush_interval_s=0.0)  # every frame due at once
    for i in range(300):
        recorder.record(_frame(i))
    # not closed, as after a SIGKILL: what was flushed is in the file
    frames = read_bus_log(path)
    assert len(frames) == 300
    assert [f.arbitration_id for f in frames[:7]] == [0x100 + i for i in range(7)]
    if suffix == ".blf":  # absolute: the header was kept current (ASC reads back relative)
        assert frames[0].timestamp == pytest.approx(START_S, abs=1e-3)
    recorder.close()
    assert len(read_bus_log(path)) == 300


def test_frames_not_yet_due_wait_in_memory_until_the_interval(tmp_path: Path) -> None:
    path = tmp_path / "bus.blf"
    recorder = BusRecorder(path, flush_interval_s=3600.0)
    for i in range(50):
        recorder.record(_frame(i))
    recorder.flush_if_due()
    assert read_bus_log(path) == []  # the header is there, the frames not yet
    recorder.close()
    assert len(read_bus_log(path)) == 50


def test_a_container_cut_short_by_a_kill_is_dropped_not_an_error(tmp_path: Path) -> None:
    path = tmp_path / "bus.blf"
    recorder = BusRecorder(path, flush_interval_s=0.0)
    for i in range(40):
        recorder.record(_frame(i))
    whole = path.stat().st_size
    recorder.record(_frame(40))
    recorder.close()
    with path.open("r+b") as f:  # the last container half written
        f.truncate(whole + (path.stat().st_size - whole) // 2)
    assert len(read_bus_log(path)) == 40


def test_a_log_with_another_suffix_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"bus\.txt: use a \.blf or \.asc file"):
        BusRecorder(tmp_path / "bus.txt")


def test_a_missing_log_is_a_config_error_naming_it(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"nothing\.blf: cannot read"):
        read_bus_log(tmp_path / "nothing.blf")


def test_a_sigkilled_plant_node_keeps_its_log_up_to_the_last_second(tmp_path: Path) -> None:
    pytest.importorskip("can_remote", reason="python-can-remote is not installed")
    from tests.drivers.can.conftest import remote_bus

    # real time, so that the log's flush interval passes several times during the run
    scenario, path = load_scenario(
        "paper-static", ["run.duration_s=2", 'run.time_mode="realtime"', "expect={}"]
    )
    with remote_bus(tmp_path, plant_may_die=True) as bus:
        uri = f"can://remote/{bus.url}?client_id=24"
        scenario = scenario.model_copy(
            update={"run": scenario.run.model_copy(update={"driver": uri})}
        )
        result = run_scenario(scenario, tmp_path / "run", base_dir=path.parent, figures=False)
        assert result.stop is None
        # read while the node runs: its newest frames are at most about a second old
        running = read_bus_log(bus.plant_log)
        assert running
        assert running[-1].timestamp >= time.time() - 2 * FLUSH_INTERVAL_S
        killed_at_s = time.time()
        os.kill(bus.plant.pid, signal.SIGKILL)
        bus.plant.wait(timeout=10)
    frames = read_bus_log(bus.plant_log)
    assert len(frames) >= 2 * 125  # the run's commands and the node's answers, 2 s at 62.5 Hz
    assert frames[-1].timestamp >= killed_at_s - 2 * FLUSH_INTERVAL_S
