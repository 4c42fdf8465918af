"""Clocks: sleep-then-spin waits (with an injected time source), and the fake clock."""

from __future__ import annotations

import itertools
import json
from collections.abc import Iterator

import numpy as np
import pytest

from hil_bench.clock import Clock, FakeClock, MonotonicClock
from hil_bench.errors import ConfigError


@pytest.fixture(autouse=True)
def _a_normal_thread(monkeypatch: pytest.MonkeyPatch) -> None:
    """These clocks wait as a normal thread's, however pytest itself is scheduled (the
    real-time cap has tests of its own, with ``realtime=`` given)."""
    monkeypatch.setattr("hil_bench.clock.is_realtime_thread", lambda: False)


class _Timeline:
    """A fake time source: each reading costs ``read_cost_s``; sleeping moves time on."""

    def __init__(
        self,
        read_cost_s: float = 1e-6,
        oversleep_s: float = 0.0,
        oversleeps_s: Iterator[float] | None = None,
    ) -> None:
        self.t_s = 0.0
        self.read_cost_s = read_cost_s
        self.oversleep_s = oversleep_s
        self.oversleeps_s = oversleeps_s  # each sleep's own, when given
        self.sleeps: list[float] = []
        self.reads = 0

    def now(self) -> float:
        self.reads += 1
        self.t_s += self.read_cost_s
        return self.t_s

    def sleep(self, duration_s: float) -> None:
        self.sleeps.append(duration_s)
        extra = next(self.oversleeps_s) if self.oversleeps_s is not None else self.oversleep_s
        self.t_s += duration_s + extra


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


def _vm_like(seed: int, typical_s: float, tail_s: float) -> Iterator[float]:
    """Sleep overshoots like this VM's: mostly ``typical_s``-ish, 1 % up to ``tail_s``."""
    rng = np.random.default_rng(seed)
    while True:
        tail = rng.random() < 0.01
        yield float(rng.uniform(0.5, 1.0) * (tail_s if tail else typical_s))


def _run_waits(
    clock: MonotonicClock, line: _Timeline, ticks: int, period_s: float, work_s: float = 0.0
) -> list[float]:
    """Wait for ``ticks`` deadlines ``period_s`` apart, after ``work_s`` of work each;
    each wake's lateness, s."""
    start = line.t_s
    late = []
    for k in range(1, ticks + 1):
        deadline = start + k * period_s
        line.t_s = max(line.t_s, deadline - period_s) + work_s
        late.append(clock.wait_until_s(deadline) - deadline)
    return late


def test_the_learned_margin_covers_the_sleeps_overshoot_at_p99() -> None:
    line = _Timeline(read_cost_s=2e-6, oversleeps_s=_vm_like(1, 200e-6, 2e-3))
    clock = MonotonicClock(now=line.now, sleep=line.sleep)
    _run_waits(clock, line, 300, 0.02)  # learning
    late = np.array(_run_waits(clock, line, 2000, 0.02))
    assert np.percentile(late, 99) < 10e-6  # the spin met the deadline in >= 99 % of ticks
    stats = clock.wait_stats()
    assert stats.late_wakes <= 0.01 * stats.waits  # (the 1 % tail, at most)
    assert 200e-6 <= stats.margin_s <= 1.25 * 2e-3 + MonotonicClock.GUARD_S
    assert stats.sleeps == stats.waits == 2300


def test_the_margin_shrinks_when_the_machine_wakes_on_time_again() -> None:
    loaded = _vm_like(2, 2e-3, 5e-3)
    quiet = _vm_like(3, 20e-6, 40e-6)
    line = _Timeline(oversleeps_s=itertools.chain(itertools.islice(loaded, 400), quiet))
    clock = MonotonicClock(now=line.now, sleep=line.sleep)
    _run_waits(clock, line, 400, 0.02)
    assert clock.spin_s > 2e-3
    _run_waits(clock, line, MonotonicClock.WINDOW + MonotonicClock.RECOMPUTE_EVERY, 0.02)
    assert clock.spin_s <= 1.25 * 40e-6 + MonotonicClock.GUARD_S + 1e-12
    assert clock.spin_s >= MonotonicClock.MIN_SPIN_S
    spun_s = clock.wait_stats().spin_s
    _run_waits(clock, line, 100, 0.02)
    # on a machine that wakes on time it spins ~0.05 ms a tick, not the fixed 1 ms
    assert (clock.wait_stats().spin_s - spun_s) / 100 < 0.1e-3


def test_at_1_khz_it_sleeps_from_the_start_and_learns() -> None:
    line = _Timeline(oversleeps_s=_vm_like(5, 20e-6, 40e-6))
    clock = MonotonicClock(now=line.now, sleep=line.sleep)
    late = _run_waits(clock, line, MonotonicClock.WARMUP_SLEEPS + 100, 1e-3, work_s=50e-6)
    stats = clock.wait_stats()
    # (the 1 ms it starts at would have spun every period)
    assert stats.sleeps >= MonotonicClock.WARMUP_SLEEPS + 90
    assert clock.spin_s < 0.1e-3
    assert max(late) < 10e-6


def test_one_early_stall_sets_the_margin_for_at_most_the_reset_time() -> None:
    stall = itertools.chain(
        itertools.islice(_vm_like(6, 100e-6, 200e-6), 100), [17e-3], _vm_like(7, 100e-6, 200e-6)
    )
    line = _Timeline(oversleeps_s=stall)
    clock = MonotonicClock(now=line.now, sleep=line.sleep)
    _run_waits(clock, line, 2000, 0.02, work_s=1e-3)
    assert clock.spin_s < 1e-3
    locked = round(MonotonicClock.SLEEPLESS_RESET_S / 0.02)  # waits that spun the period
    assert clock.wait_stats().sleeps >= 2000 - locked - 5


def test_a_margin_that_reached_the_period_is_forgotten_after_a_while_without_sleeps() -> None:
    bad_then_good = itertools.chain(
        [3e-3],
        _vm_like(9, 20e-6, 40e-6),  # the first sleep wakes 3 ms late, then on time
    )
    line = _Timeline(read_cost_s=50e-6, oversleeps_s=bad_then_good)
    clock = MonotonicClock(now=line.now, sleep=line.sleep)
    _run_waits(clock, line, 40, 2e-3)
    assert clock.spin_s > 2e-3  # spins every 2 ms period now: no sleeps, nothing learned
    assert clock.wait_stats().sleeps == 1
    ticks_in_reset = round(MonotonicClock.SLEEPLESS_RESET_S / 2e-3)
    _run_waits(clock, line, ticks_in_reset - 50, 2e-3)
    assert clock.wait_stats().sleeps == 1
    _run_waits(clock, line, MonotonicClock.WARMUP_SLEEPS + 200, 2e-3)
    assert clock.spin_s < 0.2e-3  # relearned on a machine that wakes on time
    assert clock.wait_stats().sleeps > MonotonicClock.WARMUP_SLEEPS + 150


def _quick_then_tail(tail_s: float) -> Iterator[float]:
    """Eight sleeps that wake on time, then one in ten ``tail_s`` late."""
    return itertools.chain([20e-6] * 8, itertools.cycle([20e-6] * 9 + [tail_s]))


def test_while_warming_up_each_wait_spins_its_start_so_a_rare_long_wake_is_not_late() -> None:
    # learned from the first few quick wakes alone, the margin would be ~0.05 ms and
    # every tenth wake late
    line = _Timeline(oversleeps_s=_quick_then_tail(400e-6))
    clock = MonotonicClock(now=line.now, sleep=line.sleep)
    late = _run_waits(clock, line, MonotonicClock.WARMUP_SLEEPS, 0.02)
    assert max(late) < 10e-6
    _run_waits(clock, line, MonotonicClock.RECOMPUTE_EVERY, 0.02)  # warmed up: learned
    assert clock.spin_s == pytest.approx(1.25 * 400e-6 + MonotonicClock.GUARD_S, rel=0.01)
    assert clock.spin_s < MonotonicClock.INITIAL_SPIN_S  # (the start no longer holds it)


def test_a_short_first_wait_does_not_shorten_the_warm_up_margin() -> None:
    line = _Timeline(oversleeps_s=_quick_then_tail(400e-6))
    clock = MonotonicClock(now=line.now, sleep=line.sleep)
    line.t_s = 0.02 - 0.4e-3  # tick 0's work left 0.4 ms of the first period
    clock.wait_until_s(0.02)
    late = _run_waits(clock, line, 500, 0.02)
    assert max(late) < 10e-6


def test_a_clock_reused_at_a_higher_rate_while_warming_up_still_sleeps() -> None:
    line = _Timeline(oversleeps_s=_vm_like(11, 20e-6, 40e-6))
    clock = MonotonicClock(now=line.now, sleep=line.sleep)
    _run_waits(clock, line, 100, 0.02)  # a 50 Hz loop, then a 1 kHz one on the same clock
    line.t_s += 2 * MonotonicClock.IDLE_S
    before = clock.wait_stats().sleeps
    late = _run_waits(clock, line, 500, 1e-3, work_s=50e-6)
    assert clock.wait_stats().sleeps - before >= 490  # (a 1 ms margin would spin them all)
    assert max(late) < 10e-6


def test_a_clock_left_idle_keeps_what_it_learned() -> None:
    line = _Timeline(oversleeps_s=_vm_like(10, 200e-6, 400e-6))
    clock = MonotonicClock(now=line.now, sleep=line.sleep)
    _run_waits(clock, line, MonotonicClock.WARMUP_SLEEPS + 100, 0.02)  # one loop, learned
    learned_s = clock.spin_s
    assert learned_s < MonotonicClock.INITIAL_SPIN_S
    line.t_s += 2 * MonotonicClock.SLEEPLESS_RESET_S  # none for a while
    late = _run_waits(clock, line, 50, 0.02)  # the next loop on the same clock
    assert clock.spin_s == pytest.approx(learned_s, rel=0.3)  # not forgotten, not reset
    assert max(late) < 10e-6
    assert clock.wait_stats().sleeps == MonotonicClock.WARMUP_SLEEPS + 150


def test_the_stats_have_no_overshoot_without_a_sleep() -> None:
    line = _Timeline()
    clock = MonotonicClock(spin_s=1.0, now=line.now, sleep=line.sleep)
    _run_waits(clock, line, 5, 0.01)
    stats = clock.wait_stats()
    assert stats.sleeps == 0
    assert stats.overshoot_p99_s is None
    json.dumps(stats.to_dict(), allow_nan=False)  # (meta.json and timing.json refuse NaN)


def test_the_margin_is_bounded_by_its_limits() -> None:
    line = _Timeline(oversleep_s=1.0)  # a sleep a second late, every time
    clock = MonotonicClock(now=line.now, sleep=line.sleep)
    _run_waits(clock, line, 64, 0.5)
    assert clock.spin_s == MonotonicClock.MAX_SPIN_S
    assert clock.wait_stats().late_wakes > 0


def test_a_fixed_margin_stays_fixed() -> None:
    line = _Timeline(oversleeps_s=_vm_like(4, 2e-3, 4e-3))
    clock = MonotonicClock(spin_s=3e-4, now=line.now, sleep=line.sleep)
    _run_waits(clock, line, 100, 0.02)
    assert clock.spin_s == 3e-4
    assert clock.wait_stats().late_wakes > 50  # (a margin shorter than the overshoot)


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


def test_a_realtime_thread_sleeps_a_tenth_of_a_wait_whatever_its_margin() -> None:
    """A margin longer than the wait would spin all of it; Linux stops a FIFO thread
    that spins 95 % of a second, so a real-time wait sleeps first, a tenth at least."""
    line = _Timeline()
    clock = MonotonicClock(spin_s=5e-3, now=line.now, sleep=line.sleep, realtime=lambda: True)
    clock.wait_until_s(2e-3)
    assert len(line.sleeps) == 1
    assert line.sleeps[0] == pytest.approx(0.1 * 2e-3, rel=0.05)
    normal = _Timeline()
    spinner = MonotonicClock(
        spin_s=5e-3, now=normal.now, sleep=normal.sleep, realtime=lambda: False
    )
    spinner.wait_until_s(2e-3)
    assert normal.sleeps == []  # a normal thread spins it all, as asked


def test_a_realtime_wait_shorter_than_the_spin_all_bound_is_spun_whole() -> None:
    line = _Timeline()
    clock = MonotonicClock(spin_s=5e-3, now=line.now, sleep=line.sleep, realtime=lambda: True)
    clock.wait_until_s(150e-6)  # a 15 us sleep would only wake late
    assert line.sleeps == []
    assert clock.wait_stats().capped_waits == 0


def test_a_learned_margin_longer_than_the_wait_is_capped_and_counted() -> None:
    """A slow minute taught the clock a margin above the period: a real-time loop still
    sleeps a tenth of each wait, and the stats say how many waits were cut."""
    slow = itertools.chain([10e-6] * 16, [3e-3] * 30)  # 30 sleeps woke 3 ms late
    line = _Timeline(oversleeps_s=itertools.chain(slow, itertools.repeat(10e-6)))
    clock = MonotonicClock(now=line.now, sleep=line.sleep, realtime=lambda: True)
    period_s = 2e-3
    for k in range(1, 200):
        clock.wait_until_s(k * period_s)
    before = clock.wait_stats()
    assert before.margin_s > period_s  # learned from the 3 ms overshoots
    for j in range(200, 699):
        clock.wait_until_s(j * period_s)
    after = clock.wait_stats()
    assert after.waits - before.waits == 499
    assert after.sleeps - before.sleeps == 499  # every wait slept: never a whole period spun
    assert after.capped_waits - before.capped_waits == 499
    assert after.late_wakes == before.late_wakes  # and none of them woke late
