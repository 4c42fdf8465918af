"""CameraDelay: frames arrive a fixed latency plus a seeded jitter after capture."""

import pytest

from drivers.loopback import LoopbackDriver
from drivers.wrappers import CameraDelay
from hil_bench.errors import ConfigError
from tests.drivers.wrappers.conftest import (
    PERIOD_S,
    RealTimeLoopback,
    applied,
    run_ticks,
    seqs,
)
from tests.helpers import FakeClock


def test_a_latency_of_k_samples_delivers_the_frame_captured_k_samples_ago() -> None:
    observations = run_ticks(CameraDelay(LoopbackDriver(), latency_s=0.06, period_s=PERIOD_S), 10)
    # nothing has arrived for the first 3 reads; then frame k - 3 at read k
    assert seqs(observations) == [-1, -1, -1, *range(7)]
    assert observations[5].stamp_s == pytest.approx(2 * PERIOD_S)
    # the robot's own state is current, not delayed
    assert applied(observations)[5] == 4


def test_before_any_frame_arrives_the_observation_has_no_features() -> None:
    first = run_ticks(CameraDelay(LoopbackDriver(), latency_s=0.04, period_s=PERIOD_S), 1)[0]
    assert (first.seq, first.hand_px, first.target_px, first.frame) == (-1, None, None, None)
    assert first.robot_state is not None
    assert first.truth is not None


def test_the_driver_base_counts_the_reads_before_the_first_frame_stale() -> None:
    driver = CameraDelay(LoopbackDriver(), latency_s=0.06, period_s=PERIOD_S)
    run_ticks(driver, 10)
    assert driver.stats.stale == 3


def test_in_lockstep_a_latency_must_be_a_whole_number_of_periods() -> None:
    assert (
        seqs(run_ticks(CameraDelay(LoopbackDriver(), latency_s=0.04, period_s=PERIOD_S), 4))[2] == 0
    )
    with pytest.raises(ConfigError, match="whole number"):
        CameraDelay(LoopbackDriver(), latency_s=0.03, period_s=PERIOD_S)
    with pytest.raises(ConfigError, match="whole number"):
        CameraDelay(LoopbackDriver(), jitter_s=0.01, period_s=PERIOD_S)


def test_a_negative_latency_is_refused() -> None:
    with pytest.raises(ConfigError, match="latency_s"):
        CameraDelay(LoopbackDriver(), latency_s=-0.02, period_s=PERIOD_S)


def test_jitter_delays_each_frame_by_zero_to_jitter_samples_and_repeats_for_a_seed() -> None:
    def run(seed: int) -> list[int]:
        driver = CameraDelay(
            LoopbackDriver(), latency_s=0.02, jitter_s=0.04, period_s=PERIOD_S, seed=seed
        )
        return seqs(run_ticks(driver, 60))

    first = run(5)
    assert first == run(5)
    assert first != run(6)
    # each read sees a frame captured 1 to 3 samples ago, or the last one again
    fresh = [(k, s) for k, s in enumerate(first) if s >= 0]
    assert all(k - s >= 1 for k, s in fresh)
    assert max(k - s for k, s in fresh) > 1  # the jitter showed
    assert len(set(first)) > 30


def test_in_real_time_a_frame_arrives_at_the_first_read_after_its_latency() -> None:
    clock = FakeClock()
    driver = CameraDelay(RealTimeLoopback(), latency_s=0.03, period_s=PERIOD_S, clock=clock)
    observations = run_ticks(driver, 8, clock)
    assert not driver.lockstep
    # captured at t, due at t + 30 ms: the read at t + 40 ms is the first after it
    assert seqs(observations) == [-1, -1, *range(6)]
