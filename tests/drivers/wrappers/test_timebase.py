"""Timebase: seconds to whole samples in lockstep, seconds on the clock in real time."""

import random

import pytest

from drivers.wrappers.timebase import Timebase
from hil_bench.errors import ConfigError
from tests.drivers.wrappers.conftest import PERIOD_S
from tests.helpers import FakeClock


def _lockstep() -> Timebase:
    return Timebase("t", lockstep=True, period_s=PERIOD_S, clock=FakeClock())


def test_in_lockstep_a_span_is_whole_samples_and_anything_else_is_refused() -> None:
    time = _lockstep()
    assert time.span("d", 0.06) == 3.0
    assert time.span("d", 0.0) == 0.0
    with pytest.raises(ConfigError, match=r"d = 30 ms is not a whole number of 20 ms periods"):
        time.span("d", 0.03)
    with pytest.raises(ConfigError, match="finite and >= 0"):
        time.span("d", float("inf"))


def test_in_lockstep_now_counts_samples_and_windows_are_half_open() -> None:
    time = _lockstep()
    windows = time.windows("w", [(0.02, 0.04)])
    inside = []
    for _ in range(4):
        inside.append(time.within(windows))
        time.tick()
    assert inside == [False, True, True, False]
    assert time.now() == 4.0


def test_in_real_time_spans_stay_seconds_and_windows_count_from_start() -> None:
    clock = FakeClock(100.0)
    time = Timebase("t", lockstep=False, period_s=PERIOD_S, clock=clock)
    assert time.span("d", 0.03) == 0.03
    windows = time.windows("w", [(0.05, 0.01)])
    time.start()
    clock.now_s = 100.055
    assert time.within(windows)
    assert time.now() == 100.055


def test_jitter_is_whole_samples_in_lockstep_and_seconds_in_real_time() -> None:
    rng = random.Random(0)
    draws = {_lockstep().jitter(rng, 2.0) for _ in range(200)}
    assert draws == {0.0, 1.0, 2.0}
    real = Timebase("t", lockstep=False, period_s=PERIOD_S, clock=FakeClock())
    seconds = [real.jitter(rng, 0.01) for _ in range(200)]
    assert all(0.0 <= s <= 0.01 for s in seconds)
    assert len(set(seconds)) == 200


def test_a_bad_period_is_refused() -> None:
    with pytest.raises(ConfigError, match="period_s"):
        Timebase("t", lockstep=True, period_s=0.0, clock=FakeClock())
