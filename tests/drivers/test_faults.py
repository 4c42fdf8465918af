"""The fault-injection wrapper on the loopback double: what it injects, exactly."""

import pytest

from drivers.base import DriverState
from drivers.faults import FaultyDriver
from drivers.loopback import LoopbackDriver
from drivers.types import Command, Observation
from hil_bench.errors import ConfigError, LimitError, LinkError
from hil_bench.scenarios.schema import FaultsSpec

PERIOD_S = 0.02


def _faulty(**faults: object) -> FaultyDriver:
    return FaultyDriver(LoopbackDriver(), FaultsSpec(**faults), period_s=PERIOD_S, seed=3)


def _run(driver: FaultyDriver, ticks: int) -> list:
    observations = []
    with driver:
        for k in range(ticks):
            observations.append(driver.read())
            driver.write(Command(k, (1.0, 0.0, 0.0), k * PERIOD_S))
            driver.advance(PERIOD_S)
    return observations


def test_camera_latency_delivers_the_frame_captured_k_samples_ago() -> None:
    observations = _run(_faulty(camera_latency=3), 10)
    # nothing has arrived for the first 3 reads; then frame k - 3 at read k
    assert [o.seq for o in observations[:3]] == [-1, -1, -1]
    assert [o.seq for o in observations[3:]] == list(range(7))
    assert observations[5].stamp_s == pytest.approx(2 * PERIOD_S)
    # the robot's own state is current, not delayed
    assert observations[5].robot_state.last_applied_seq == 4


def test_camera_latency_in_milliseconds_must_be_whole_periods_in_lockstep() -> None:
    assert _run(_faulty(camera_latency="40ms"), 4)[2].seq == 0
    with pytest.raises(ConfigError, match="whole number"):
        _faulty(camera_latency="30ms")


def test_command_latency_applies_each_command_k_samples_later() -> None:
    observations = _run(_faulty(command_latency=2), 8)
    # command j is applied at the advance of tick j + 2, seen at read j + 3
    assert observations[3].robot_state.last_applied_seq == 0
    assert observations[7].robot_state.last_applied_seq == 4


def test_command_drops_are_counted_and_never_reach_the_robot() -> None:
    driver = _faulty(command_drop_rate=0.3)
    applied = set()
    with driver:
        for k in range(200):
            applied.add(driver.read().robot_state.last_applied_seq)
            driver.write(Command(k, (1.0, 0.0, 0.0), k * PERIOD_S))
            driver.advance(PERIOD_S)
        applied.add(driver.read().robot_state.last_applied_seq)
    never_applied = [k for k in range(200) if k not in applied]
    assert driver.injected.commands_dropped == len(never_applied)
    assert 30 < driver.injected.commands_dropped < 90


def test_a_frozen_camera_repeats_the_same_frame_for_its_window() -> None:
    driver = _faulty(freeze=[{"start": 4, "length": 5}])
    observations = _run(driver, 12)
    assert [o.seq for o in observations] == [0, 1, 2, 3, 3, 3, 3, 3, 3, 9, 10, 11]
    assert driver.stats.stale == 5
    assert driver.injected.frozen_reads == 5


def test_a_burst_stops_frames_and_commands_for_its_window() -> None:
    driver = _faulty(burst=[{"start": 2, "length": 3}])
    observations = _run(driver, 8)
    assert [o.seq for o in observations] == [0, 1, 1, 1, 1, 5, 6, 7]
    assert driver.injected.commands_dropped == 3


def test_frame_drops_duplicates_and_reorders_show_as_stale_observations() -> None:
    driver = _faulty(frame_drop_rate=0.1, duplicate_rate=0.1, reorder_rate=0.1)
    _run(driver, 300)
    injected = driver.injected
    assert injected.frames_dropped > 0
    assert injected.frames_duplicated > 0
    assert injected.frames_reordered > 0
    assert driver.stats.stale > 0


def test_duplicated_and_reordered_commands_are_refused_by_the_robot_side() -> None:
    driver = _faulty(duplicate_rate=0.2, reorder_rate=0.1)
    _run(driver, 200)
    injected = driver.injected
    assert injected.commands_refused_downstream == (
        injected.commands_duplicated + injected.commands_reordered
    )


def test_the_same_seed_injects_the_same_faults() -> None:
    first = _run(_faulty(frame_drop_rate=0.2, camera_jitter=2), 50)
    second = _run(_faulty(frame_drop_rate=0.2, camera_jitter=2), 50)
    assert [o.seq for o in first] == [o.seq for o in second]


class _WallClock:
    """A fake monotonic clock, advanced by hand (no sleeping)."""

    def __init__(self) -> None:
        self.now_s = 50.0

    def __call__(self) -> float:
        return self.now_s


def test_in_real_time_delays_are_milliseconds_on_the_clock() -> None:
    from drivers.sim import SimDriver
    from hil_bench.scenarios import load_scenario

    clock = _WallClock()
    scenario, _ = load_scenario("paper-static")
    inner = SimDriver(scenario=scenario, time_mode="realtime", clock=clock)
    driver = FaultyDriver(
        inner,
        FaultsSpec(camera_latency="30ms", command_latency="10ms"),
        period_s=PERIOD_S,
        clock=clock,
    )
    seen, applied = [], []
    with driver:
        assert not driver.lockstep
        for k in range(10):  # ticks 20 ms apart on the fake clock
            obs = driver.read()
            seen.append((obs.seq, obs.stamp_s))
            applied.append(obs.robot_state.last_applied_seq)
            driver.write(Command(k, (10.0, 0.0, 0.0), k * PERIOD_S))
            clock.now_s += PERIOD_S
    # a frame captured at t is delivered at the first read at or after t + 30 ms,
    # i.e. two ticks later (40 ms); nothing has arrived before that
    assert [s for s, _ in seen[:2]] == [-1, -1]
    assert [s for s, _ in seen[2:]] == list(range(8))
    # a command written at t reaches the robot at the first call at or after t + 10 ms:
    # the next read, which then reports the one before it applied
    assert applied[3] == 1


class _RefusingLoopback(LoopbackDriver):
    """A plant that refuses odd seqs for their value, or whose link fails on a read."""

    def __init__(self, link_fails_at_read: int | None = None) -> None:
        super().__init__()
        self.link_fails_at_read = link_fails_at_read
        self.hooks: list[str] = []

    def _write(self, cmd: Command) -> None:
        if cmd.seq % 2:
            raise LimitError(f"command {cmd.seq}: out of range")
        super()._write(cmd)

    def _read(self) -> Observation:
        if self.link_fails_at_read is not None and self.stats.reads == self.link_fails_at_read:
            raise LinkError("the plant server 127.0.0.1:5000 is down")
        return super()._read()

    def _deactivate(self) -> None:
        self.hooks.append("deactivate")
        super()._deactivate()

    def _close(self) -> None:
        self.hooks.append("close")
        super()._close()


def test_commands_the_plant_refuses_are_counted_and_leave_both_drivers_active() -> None:
    inner = _RefusingLoopback()
    driver = FaultyDriver(inner, FaultsSpec(), period_s=PERIOD_S)
    with driver:
        for k in range(6):
            driver.read()
            driver.write(Command(k, (1.0, 0.0, 0.0), k * PERIOD_S))
            driver.advance(PERIOD_S)
        assert (driver.state, inner.state) == (DriverState.ACTIVE, DriverState.ACTIVE)
        assert driver.injected.commands_refused_downstream == 3
        assert inner.stats.writes == 3


def test_a_link_error_inside_puts_both_in_error_and_close_still_closes_both() -> None:
    inner = _RefusingLoopback(link_fails_at_read=2)
    driver = FaultyDriver(inner, FaultsSpec(), period_s=PERIOD_S)
    with pytest.raises(LinkError, match=r"127\.0\.0\.1:5000"):
        _run(driver, 4)  # closes the driver on the way out
    assert (driver.state, inner.state) == (DriverState.CLOSED, DriverState.CLOSED)
    assert inner.hooks == ["deactivate", "close"]  # the robot was told to stop, then released
