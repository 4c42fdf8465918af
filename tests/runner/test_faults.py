"""wrap_faults: a scenario's [faults] table as a stack of driver wrappers."""

from __future__ import annotations

from typing import Any

import pytest

from drivers.base import Driver
from drivers.loopback import LoopbackDriver
from drivers.types import Command
from hil_bench.errors import ConfigError
from hil_bench.runner.faults import wrap_faults
from hil_bench.scenarios.schema import FaultsSpec
from tests.drivers.wrappers.conftest import PERIOD_S, run_ticks
from tests.helpers import FakeClock


def _wrapped(run_seed: int = 3, **faults: Any) -> Driver:
    return wrap_faults(LoopbackDriver(), FaultsSpec(**faults), period_s=PERIOD_S, seed=run_seed)


def test_without_faults_the_driver_is_returned_as_it_is() -> None:
    inner = LoopbackDriver()
    assert wrap_faults(inner, FaultsSpec(), period_s=PERIOD_S, seed=0) is inner


def test_only_the_wrappers_asked_for_are_stacked_in_the_documented_order() -> None:
    every = _wrapped(
        camera_latency=1,
        command_jitter=1,
        frame_drop_rate=0.1,
        duplicate_rate=0.1,
        reorder_rate=0.1,
        freeze=[{"start": 4, "length": 1}],
        burst=[{"start": 8, "length": 1}],
    )
    assert every.name == (
        "Burst(Freeze(CameraDelay(CommandDelay(Duplicate(Reorder(Drop(loopback)))))))"
    )
    assert _wrapped(command_latency="40ms").name == "CommandDelay(loopback)"
    assert _wrapped(command_drop_rate=0.1).name == "Drop(loopback)"


def test_durations_in_samples_and_in_ms_are_the_same_delay() -> None:
    in_samples = [o.seq for o in run_ticks(_wrapped(camera_latency=2), 6)]
    in_ms = [o.seq for o in run_ticks(_wrapped(camera_latency="40ms"), 6)]
    assert in_samples == in_ms == [-1, -1, 0, 1, 2, 3]


def test_a_duration_that_is_not_whole_periods_in_lockstep_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match=r"^faults: .*whole number"):
        _wrapped(camera_latency="30ms")
    with pytest.raises(ConfigError, match="whole number"):
        _wrapped(burst=[{"start": "10ms", "length": 1}])


def test_frame_drops_duplicates_and_reorders_show_as_stale_observations() -> None:
    driver = _wrapped(frame_drop_rate=0.1, duplicate_rate=0.1, reorder_rate=0.1)
    run_ticks(driver, 300)
    injected = driver.injected_counts()
    assert injected["frames_dropped"] > 0
    assert injected["frames_duplicated"] > 0
    assert injected["frames_reordered"] > 0
    assert driver.stats.stale > 0


def test_duplicated_and_reordered_commands_are_refused_by_the_robot_side() -> None:
    driver = _wrapped(duplicate_rate=0.2, reorder_rate=0.1)
    run_ticks(driver, 200)
    injected = driver.injected_counts()
    assert injected["commands_duplicated"] > 0
    assert injected["commands_reordered"] > 0
    assert injected["commands_refused_downstream"] == (
        injected["commands_duplicated"] + injected["commands_reordered"]
    )


def test_the_same_seed_injects_the_same_faults_and_faults_seed_wins() -> None:
    faults = {"frame_drop_rate": 0.2, "camera_jitter": 2, "command_drop_rate": 0.2}

    def run(**kwargs: Any) -> list[tuple[int, int]]:
        return [
            (o.seq, o.robot_state.last_applied_seq)  # type: ignore[union-attr]
            for o in run_ticks(_wrapped(**kwargs), 50)
        ]

    first = run(**faults)
    assert first == run(**faults)
    assert first != run(run_seed=4, **faults)
    assert first == run(run_seed=4, seed=3, **faults)  # [faults] seed wins over the run's


def test_in_real_time_delays_are_milliseconds_on_the_clock() -> None:
    from hil_bench.scenarios import load_scenario
    from tests.helpers import driver_for

    clock = FakeClock()
    scenario, _ = load_scenario("paper-static")
    inner = driver_for("sim?time_mode=realtime", scenario, clock=clock)
    driver = wrap_faults(
        inner,
        FaultsSpec(camera_latency="30ms", command_latency="10ms"),
        period_s=PERIOD_S,
        seed=0,
        clock=clock,
    )
    seen, applied = [], []
    with driver:
        assert not driver.lockstep
        for k in range(10):  # ticks 20 ms apart on the fake clock
            obs = driver.read()
            seen.append(obs.seq)
            applied.append(obs.robot_state.last_applied_seq)  # type: ignore[union-attr]
            driver.write(Command(k, (10.0, 0.0, 0.0), k * PERIOD_S))
            clock.now_s += PERIOD_S
    # a frame captured at t is delivered at the first read at or after t + 30 ms,
    # i.e. two ticks later (40 ms); nothing has arrived before that
    assert seen[:2] == [-1, -1]
    assert seen[2:] == list(range(8))
    # a command written at t reaches the robot at the first call at or after t + 10 ms
    # (the next read, t + 20 ms) and moves the hand from the next 16 ms servo cycle on:
    # command 0 (written at 0, arrived at 20 ms) from 32 ms, which the read at 60 ms
    # (cycles completed to 48 ms) reports; by the read at 80 ms (cycles to 80 ms)
    # command 2 (arrived at 60 ms) has moved the hand from 64 ms on
    assert applied[3] == 0
    assert applied[4] == 2
