"""CommandDelay: commands reach the robot a fixed latency plus a seeded jitter later."""

import pytest

from drivers.loopback import LoopbackDriver
from drivers.types import Command
from drivers.wrappers import CommandDelay
from hil_bench.errors import ConfigError
from tests.drivers.wrappers.conftest import (
    PERIOD_S,
    RealTimeLoopback,
    applied,
    run_ticks,
    seqs,
)
from tests.helpers import FakeClock


def test_a_latency_of_k_samples_applies_each_command_k_samples_later() -> None:
    observations = run_ticks(CommandDelay(LoopbackDriver(), latency_s=0.04, period_s=PERIOD_S), 8)
    # command j is applied at the advance of tick j + 2, seen at read j + 3
    assert applied(observations) == [-1, -1, -1, 0, 1, 2, 3, 4]
    # the camera channel is untouched
    assert seqs(observations) == list(range(8))


def test_in_lockstep_a_latency_must_be_a_whole_number_of_periods() -> None:
    with pytest.raises(ConfigError, match="whole number"):
        CommandDelay(LoopbackDriver(), latency_s=0.05, period_s=PERIOD_S)


def test_commands_in_flight_are_forgotten_on_deactivate() -> None:
    inner = LoopbackDriver()
    driver = CommandDelay(inner, latency_s=0.04, period_s=PERIOD_S)
    with driver:
        driver.write(Command(0, (1.0, 0.0, 0.0), 0.0))
        driver.deactivate()
        for _ in range(4):
            driver.advance(PERIOD_S)
        assert driver.read().robot_state.last_applied_seq == -1  # type: ignore[union-attr]
    assert inner.stats.writes == 0


def test_a_command_overtaken_through_jitter_is_refused_downstream_and_counted() -> None:
    driver = CommandDelay(LoopbackDriver(), jitter_s=0.06, period_s=PERIOD_S, seed=1)
    observations = run_ticks(driver, 200)
    refused = driver.injected["commands_refused_downstream"]
    assert refused > 0
    # every command was applied or refused, but the last few still in flight (<= 3 samples)
    assert 197 <= driver.unwrapped.stats.writes + refused <= 200
    assert applied(observations) == sorted(applied(observations))  # never goes back


def test_in_real_time_a_command_reaches_the_robot_at_the_first_call_after_its_latency() -> None:
    clock = FakeClock()
    driver = CommandDelay(RealTimeLoopback(), latency_s=0.01, period_s=PERIOD_S, clock=clock)
    observations = run_ticks(driver, 6, clock)
    # written at t, due at t + 10 ms: written to the plant at the next read (t + 20 ms),
    # applied by the advance after it, seen at the read after that
    assert applied(observations) == [-1, -1, 0, 1, 2, 3]
