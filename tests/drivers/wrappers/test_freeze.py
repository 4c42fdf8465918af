"""Freeze: the camera repeats its frame for windows of time."""

import pytest

from drivers.loopback import LoopbackDriver
from drivers.wrappers import CameraDelay, Freeze
from hil_bench.errors import ConfigError
from tests.drivers.wrappers.conftest import (
    PERIOD_S,
    RealTimeLoopback,
    applied,
    run_ticks,
    seqs,
)
from tests.helpers import FakeClock


def test_a_frozen_camera_repeats_the_same_frame_for_its_window() -> None:
    driver = Freeze(LoopbackDriver(), windows_s=[(0.08, 0.1)], period_s=PERIOD_S)
    observations = run_ticks(driver, 12)
    assert seqs(observations) == [0, 1, 2, 3, 3, 3, 3, 3, 3, 9, 10, 11]
    assert driver.stats.stale == 5
    assert driver.injected["frozen_reads"] == 5
    assert applied(observations)[7] == 6  # the robot state is current


def test_windows_count_each_read_inside_and_several_windows_add_up() -> None:
    driver = Freeze(LoopbackDriver(), windows_s=[(0.02, 0.04), (0.16, 0.02)], period_s=PERIOD_S)
    assert seqs(run_ticks(driver, 10)) == [0, 0, 0, 3, 4, 5, 6, 7, 7, 9]
    assert driver.injected["frozen_reads"] == 3


def test_a_window_open_before_the_first_frame_passes_observations_until_one_is_delivered() -> None:
    driver = Freeze(LoopbackDriver(), windows_s=[(0.0, 0.06)], period_s=PERIOD_S)
    assert seqs(run_ticks(driver, 5)) == [0, 0, 0, 3, 4]


def test_after_a_freeze_over_a_delayed_camera_the_newest_frame_arrived_is_delivered() -> None:
    inner = CameraDelay(LoopbackDriver(), latency_s=0.04, period_s=PERIOD_S)
    driver = Freeze(inner, windows_s=[(0.08, 0.06)], period_s=PERIOD_S)
    assert seqs(run_ticks(driver, 10)) == [-1, -1, 0, 1, 1, 1, 1, 5, 6, 7]


def test_in_lockstep_a_window_must_be_whole_periods() -> None:
    with pytest.raises(ConfigError, match="whole number"):
        Freeze(LoopbackDriver(), windows_s=[(0.05, 0.02)], period_s=PERIOD_S)


def test_in_real_time_a_window_is_seconds_from_activation() -> None:
    clock = FakeClock()
    driver = Freeze(RealTimeLoopback(), windows_s=[(0.05, 0.03)], period_s=PERIOD_S, clock=clock)
    # reads at 0, 20, 40, 60, 80, 100 ms: only 60 ms lies in [50, 80) ms
    assert seqs(run_ticks(driver, 6, clock)) == [0, 1, 2, 2, 4, 5]
