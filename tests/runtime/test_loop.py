"""The fixed-period loop: absolute deadlines, overrun policy, stage timings, lockstep.

Every test runs on a FakeClock or in lockstep; nothing sleeps.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from drivers.base import Driver
from drivers.lifecycle import DriverState
from drivers.loopback import LoopbackDriver
from drivers.types import Command, Observation
from hil_bench.clock import FakeClock
from hil_bench.errors import ConfigError, LifecycleError
from hil_bench.runtime import (
    FixedPeriodLoop,
    StopReason,
    Tick,
    TickOutcome,
    TimeMode,
)
from hil_bench.types import Vector3

H_S = 0.02


def _zero(obs: Observation, tick: Tick) -> Vector3:
    return (0.0, 0.0, 0.0)


def _active_loopback(**kwargs: object) -> LoopbackDriver:
    d = LoopbackDriver(**kwargs)  # type: ignore[arg-type]
    d.configure()
    d.activate()
    return d


class _RealTimeDouble(LoopbackDriver):
    """A loopback that claims real time (to run the REALTIME path)."""

    @property
    def lockstep(self) -> bool:
        return False


def test_lockstep_never_waits_and_advances_the_plant_one_period_per_tick() -> None:
    clock = FakeClock()
    d = _active_loopback()
    result = FixedPeriodLoop(d, _zero, period_s=H_S, clock=clock, max_ticks=100).run()
    assert result.reason is StopReason.MAX_TICKS
    assert result.ticks == 100
    assert clock.waits == 0
    assert d.plant_time_s == pytest.approx(100 * H_S, abs=1e-12)
    assert d.stats.writes == 100
    assert d.stats.advances == 100
    assert d.last_command_seq == 99


def test_a_proportional_controller_closes_the_loop_on_loopback() -> None:
    j = np.array(((0.8, 0.1, 0.05), (-0.1, 0.6, 0.05)))
    gain = np.linalg.pinv(j)  # mm/px

    def control(obs: Observation, tick: Tick) -> Vector3:
        assert obs.hand_px is not None
        assert obs.target_px is not None
        err = np.subtract(obs.target_px, obs.hand_px)
        u = 2.0 * gain @ err
        return (float(u[0]), float(u[1]), float(u[2]))

    d = _active_loopback(jacobian_px_per_mm=tuple(map(tuple, j)), target_px=(200.0, -100.0))
    result = FixedPeriodLoop(d, control, period_s=H_S, duration_s=5.0).run()
    assert result.reason is StopReason.DURATION
    assert result.ticks == 250
    assert result.last_observation is not None
    assert_allclose(d.read().hand_px, (200.0, -100.0), atol=1e-2)  # type: ignore[arg-type]


def test_commands_carry_increasing_seq_and_nominal_stamps_in_lockstep() -> None:
    sent: list[Command] = []
    d = _active_loopback()
    d.write(Command(41, (0.0, 0.0, 0.0), 0.0))  # an earlier run's last command

    def on_tick(outcome: TickOutcome) -> None:
        assert outcome.command is not None
        sent.append(outcome.command)

    FixedPeriodLoop(d, _zero, period_s=H_S, max_ticks=3, on_tick=on_tick).run()
    assert [c.seq for c in sent] == [42, 43, 44]
    assert [c.stamp_s for c in sent] == [0.0, H_S, 2 * H_S]


def test_the_stop_condition_logs_its_tick_without_a_command_and_ends_the_run() -> None:
    outcomes: list[TickOutcome] = []
    d = _active_loopback()
    loop = FixedPeriodLoop(
        d,
        _zero,
        period_s=H_S,
        max_ticks=100,
        stop=lambda obs, tick: tick.index == 7,
        on_tick=outcomes.append,
    )
    result = loop.run()
    assert result.reason is StopReason.STOP_CONDITION
    assert result.ticks == 8 == len(outcomes)
    assert outcomes[-1].final
    assert outcomes[-1].command is None
    assert not any(o.final for o in outcomes[:-1])
    assert d.stats.writes == 7
    assert d.stats.advances == 7


def test_control_returning_none_sends_nothing() -> None:
    d = _active_loopback()
    FixedPeriodLoop(d, lambda obs, tick: None, period_s=H_S, max_ticks=5).run()
    assert d.stats.writes == 0
    assert d.stats.advances == 5


def test_detect_runs_between_acquire_and_control() -> None:
    seen: list[tuple[float, float] | None] = []

    def detect(obs: Observation, tick: Tick) -> Observation:
        return Observation(obs.seq, obs.stamp_s, (1.0, 2.0), obs.target_px, None, obs.robot_state)

    def control(obs: Observation, tick: Tick) -> Vector3:
        seen.append(obs.hand_px)
        return (0.0, 0.0, 0.0)

    d = _active_loopback(frame_shape_hw=(2, 2))
    FixedPeriodLoop(d, control, period_s=H_S, max_ticks=2, detect=detect).run()
    assert seen == [(1.0, 2.0), (1.0, 2.0)]


def test_duration_counts_nominal_deadlines_without_float_slip() -> None:
    for duration_s, h, ticks in [(1.0, 0.02, 50), (0.3, 0.1, 3), (0.0, 0.02, 0), (0.05, 0.02, 3)]:
        result = FixedPeriodLoop(_active_loopback(), _zero, period_s=h, duration_s=duration_s).run()
        assert result.ticks == ticks, (duration_s, h)


def test_real_time_ticks_start_exactly_on_absolute_deadlines() -> None:
    clock = FakeClock(start_s=1000.0, step_per_read_s=1e-4)
    d = _active_loopback()
    loop = FixedPeriodLoop(
        d, _zero, period_s=H_S, mode=TimeMode.REALTIME, clock=clock, max_ticks=200
    )
    result = loop.run()
    rec = result.record
    assert result.overruns == 0
    # tick 0 is due at t0 itself, so it starts one clock reading late; then none is
    assert_allclose(
        rec.column("start_s"), H_S * np.arange(200) + np.r_[1e-4, np.zeros(199)], atol=1e-9
    )
    assert_allclose(rec.period_error_s()[1:], 0.0, atol=1e-9)
    assert_allclose(rec.lateness_s()[1:], 0.0, atol=1e-9)
    for stage in ("acquire", "detect", "control", "send", "advance", "log"):
        assert_allclose(rec.stage_durations_s()[stage], 1e-4, rtol=1e-6)
    summary = rec.summary()
    assert summary.ticks == 200
    assert summary.period.p50_s == pytest.approx(H_S)


def test_an_overrun_is_counted_and_skips_to_the_next_future_deadline() -> None:
    clock = FakeClock()
    outcomes: list[TickOutcome] = []

    def slow_on_tick_3(obs: Observation, tick: Tick) -> Vector3:
        if tick.index == 3:
            clock.advance(1.5 * H_S)  # tick 3 ends at 4.5 h, after deadline 4 h
        return (0.0, 0.0, 0.0)

    d = _active_loopback()
    loop = FixedPeriodLoop(
        d,
        slow_on_tick_3,
        period_s=H_S,
        mode=TimeMode.REALTIME,
        clock=clock,
        max_ticks=6,
        on_tick=outcomes.append,
    )
    result = loop.run()
    assert (result.overruns, result.skipped_deadlines) == (1, 1)
    assert [o.tick.slot for o in outcomes] == [0, 1, 2, 3, 5, 6]
    assert outcomes[4].tick.dt_s == pytest.approx(2 * H_S)
    assert outcomes[4].timing.skipped_before == 1
    assert outcomes[4].timing.period_s == pytest.approx(2 * H_S)
    assert outcomes[4].timing.period_error_s == pytest.approx(0.0, abs=1e-12)
    assert_allclose(result.record.column("start_s")[4:], [5 * H_S, 6 * H_S], atol=1e-12)


def test_stage_timings_reach_on_tick() -> None:
    clock = FakeClock(step_per_read_s=1e-3)
    timings = []
    loop = FixedPeriodLoop(
        _active_loopback(),
        _zero,
        period_s=H_S,
        mode=TimeMode.REALTIME,
        clock=clock,
        max_ticks=3,
        on_tick=lambda o: timings.append(o.timing),
    )
    loop.run()
    assert math.isnan(timings[0].period_s)
    assert timings[1].period_s == pytest.approx(H_S - 1e-3)  # tick 0 woke 1 reading late
    assert timings[2].period_s == pytest.approx(H_S)
    assert timings[2].lateness_s == 0.0
    assert timings[2].acquire_s == pytest.approx(1e-3)
    assert timings[2].send_s == pytest.approx(1e-3)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(st.lists(st.floats(min_value=0.0, max_value=3.5), min_size=1, max_size=40))
def test_no_burst_no_drift_for_any_pattern_of_slow_ticks(work_periods: list[float]) -> None:
    """Ticks start on deadlines, never closer than h, and overruns count the late ticks."""
    clock = FakeClock()
    late = 0

    def work(obs: Observation, tick: Tick) -> Vector3:
        nonlocal late
        clock.advance(work_periods[tick.index] * H_S)
        late += work_periods[tick.index] > 1.0
        return (0.0, 0.0, 0.0)

    result = FixedPeriodLoop(
        _active_loopback(),
        work,
        period_s=H_S,
        mode=TimeMode.REALTIME,
        clock=clock,
        max_ticks=len(work_periods),
    ).run()
    rec = result.record
    start, slot = rec.column("start_s"), rec.column("slot")
    assert_allclose(start, slot * H_S, atol=1e-9)  # on a deadline, always
    assert np.all(np.diff(start) >= H_S - 1e-9)  # never a burst
    assert result.overruns == late
    skipped_between = int(slot[-1]) - len(rec) + 1
    if work_periods[-1] <= 1.0:  # else the last tick's overrun also skipped deadlines
        assert result.skipped_deadlines == skipped_between
    assert result.skipped_deadlines >= skipped_between


def test_keyboard_interrupt_ends_the_run_with_the_ticks_so_far() -> None:
    def control(obs: Observation, tick: Tick) -> Vector3:
        if tick.index == 5:
            raise KeyboardInterrupt
        return (0.0, 0.0, 0.0)

    d = _active_loopback()
    result = FixedPeriodLoop(d, control, period_s=H_S, max_ticks=100).run()
    assert result.reason is StopReason.INTERRUPTED
    assert result.ticks == 5 == len(result.record.column("end_s"))
    assert d.state is DriverState.ACTIVE  # the caller finalises and closes
    d.close()


def test_other_errors_propagate_and_keep_the_record() -> None:
    def control(obs: Observation, tick: Tick) -> Vector3:
        if tick.index == 4:
            raise ZeroDivisionError
        return (0.0, 0.0, 0.0)

    loop = FixedPeriodLoop(_active_loopback(), control, period_s=H_S, max_ticks=10)
    with pytest.raises(ZeroDivisionError):
        loop.run()
    assert len(loop.record) == 4


def test_lockstep_summary_has_stage_timings_but_no_period_error() -> None:
    rec = FixedPeriodLoop(_active_loopback(), _zero, period_s=H_S, max_ticks=20).run().record
    summary = rec.summary()
    assert summary.mode is TimeMode.LOCKSTEP
    assert math.isnan(summary.period_error.p99_s)
    assert math.isnan(summary.lateness.max_s)
    assert summary.stages["acquire"].max_s >= 0.0
    assert summary.wall_s > 0.0


def test_the_loop_needs_an_active_driver() -> None:
    d = LoopbackDriver()
    with pytest.raises(LifecycleError, match="ACTIVE"):
        FixedPeriodLoop(d, _zero, period_s=H_S, max_ticks=1).run()


@pytest.mark.parametrize(
    "kwargs",
    [
        {"period_s": 0.0, "max_ticks": 1},
        {"period_s": math.nan, "max_ticks": 1},
        {"period_s": H_S, "max_ticks": -1},
        {"period_s": H_S, "duration_s": math.inf},
        {"period_s": H_S},  # lockstep without a bound
    ],
)
def test_bad_loop_settings_are_config_errors(kwargs: dict[str, float]) -> None:
    with pytest.raises(ConfigError):
        FixedPeriodLoop(_active_loopback(), _zero, **kwargs)  # type: ignore[arg-type]


def test_a_lockstep_loop_refuses_a_real_time_driver() -> None:
    driver: Driver = _RealTimeDouble()
    with pytest.raises(ConfigError, match="lockstep driver"):
        FixedPeriodLoop(driver, _zero, period_s=H_S, max_ticks=1)


def test_a_loop_that_keeps_no_stamps_keeps_its_slots_and_refuses_the_stamp_columns() -> None:
    loop = FixedPeriodLoop(_active_loopback(), _zero, period_s=H_S, max_ticks=12, keep_stamps=False)
    result = loop.run()
    assert result.ticks == 12 == len(result.record)
    assert list(result.record.slot) == list(range(12))
    assert len(result.record._values) == 0  # (8 bytes a tick, not 64)
    with pytest.raises(ValueError, match="keeps only the slots"):
        result.record.column("end_s")
