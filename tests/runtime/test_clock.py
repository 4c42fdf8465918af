"""Clocks: sleep-then-spin waits (with an injected time source), and the fake clock."""

from __future__ import annotations

import pytest

from hil_bench.clock import Clock, FakeClock, MonotonicClock
from hil_bench.errors import ConfigError


class _Timeline:
    """A fake time source: each reading costs ``read_cost_s``; sleeping moves time on."""

    def __init__(self, read_cost_s: float = 1e-6, oversleep_s: float = 0.0) -> None:
        self.t_s = 0.0
        self.read_cost_s = read_cost_s
        self.oversleep_s = oversleep_s
        self.sleeps: list[float] = []
        self.reads = 0

    def now(self) -> float:
        self.reads += 1
        self.t_s += self.read_cost_s
        return self.t_s

    def sleep(self, duration_s: float) -> None:
        self.sleeps.append(duration_s)
        self.t_s += duration_s + self.oversleep_s


def test_monotonic_clock_sleeps_most_of_the_way_then_spins() -> None:
    line = _Timeline(read_cost_s=1e-6)
    clock = MonotonicClock(spin_s=1e-3, now=line.now, sleep=line.sleep)
    woke_s = clock.wait_until_s(0.02)
    assert len(line.sleeps) == 1
    assert line.sleeps[0] == pytest.approx(0.02 - 1e-3 - 1e-6)
    assert 0.02 <= woke_s < 0.02 + 2e-6
    assert line.reads > 100  # the last millisecond was spun


def test_spinning_absorbs_an_oversleep_shorter_than_spin_s() -> None:
    line = _Timeline(read_cost_s=1e-6, oversleep_s=4e-4)
    clock = MonotonicClock(spin_s=1e-3, now=line.now, sleep=line.sleep)
    assert clock.wait_until_s(0.02) < 0.02 + 2e-6


def test_a_past_deadline_returns_at_once_without_sleeping() -> None:
    line = _Timeline()
    line.t_s = 5.0
    clock = MonotonicClock(now=line.now, sleep=line.sleep)
    assert clock.wait_until_s(1.0) == pytest.approx(5.0, abs=1e-5)
    assert line.sleeps == []


def test_spin_zero_sleeps_the_whole_way() -> None:
    line = _Timeline(oversleep_s=1e-4)
    clock = MonotonicClock(spin_s=0.0, now=line.now, sleep=line.sleep)
    woke_s = clock.wait_until_s(0.01)
    assert woke_s == pytest.approx(0.01 + 1e-4, abs=1e-5)


def test_real_monotonic_clock_reads_increasing_time_and_returns_past_deadlines() -> None:
    clock = MonotonicClock()
    a = clock.now_s()
    assert clock.wait_until_s(a - 1.0) >= a  # a past deadline: no wait
    assert isinstance(clock, Clock)


def test_fake_clock_moves_only_when_told() -> None:
    clock = FakeClock(start_s=10.0)
    assert clock.now_s() == clock.now_s() == 10.0
    clock.advance(0.5)
    assert clock.wait_until_s(11.0) == 11.0
    assert clock.wait_until_s(3.0) == 11.0  # past: no jump back
    assert clock.waits == 1
    assert isinstance(clock, Clock)


def test_fake_clock_step_per_read() -> None:
    clock = FakeClock(step_per_read_s=0.25)
    assert [clock.now_s() for _ in range(3)] == [0.0, 0.25, 0.5]


@pytest.mark.parametrize(
    "make",
    [
        lambda: MonotonicClock(spin_s=-1.0),
        lambda: FakeClock(step_per_read_s=-1.0),
        lambda: FakeClock().advance(-1.0),
    ],
)
def test_bad_clock_arguments_are_config_errors(make: object) -> None:
    with pytest.raises(ConfigError):
        make()  # type: ignore[operator]
