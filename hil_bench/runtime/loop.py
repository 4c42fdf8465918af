"""The fixed-period loop: the one place that owns time.

One tick, for tick slot ``j`` with deadline ``t0 + j*h`` (see ``docs/loop.md``)::

    wait until the deadline (real time) | no wait (lockstep)
    acquire  obs = driver.read()
    detect   obs = detect(obs, tick)            frame -> px, or pass-through
    stop?    stop(obs, tick) True -> log this tick (final, no command), end the run
             (stop or control raising RunStopped: the same, reason SUPERVISOR)
    control  u = control(obs, tick)             velocity mm/s, or None to send nothing
    send     driver.write(Command(seq, u, stamp_s))
    advance  driver.advance(h)                  lockstep plant steps exactly h
    log      on_tick(TickOutcome)

Deadlines are absolute, ``t0 + j*h``, so timing errors never accumulate. When a
tick ends after the next deadline it is an *overrun*: the loop counts it and
moves to the first deadline still in the future, skipping the missed ones; it
never runs ticks back to back to catch up. Lockstep mode never waits, so it
runs as fast as the machine allows and its tick times are virtual (``j*h``).

A command gets ``seq = driver.last_command_seq + 1 + tick.index`` (at start)
and ``stamp_s`` = the tick's nominal time ``slot*h`` (lockstep, deterministic)
or the loop-clock time after control, relative to the start (real time).
The loop calls ``driver.advance(h)`` every tick in both modes: a lockstep
driver in a real-time loop is thereby paced to the wall clock, a real-time
driver ignores it.

Each tick's clock readings go to a :class:`TimingRecord` (append-only arrays of
floats, no per-tick numpy work); ``on_tick`` receives the tick's
:class:`TickTiming` (stages up to advance) with its outcome.

``KeyboardInterrupt`` ends the run cleanly:
:meth:`FixedPeriodLoop.run` returns a result with reason ``INTERRUPTED`` and
the ticks completed so far. Any other exception propagates; ``loop.record``
still holds every completed tick.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum

from drivers.base import Driver
from drivers.lifecycle import DriverState
from drivers.types import Command, Observation
from hil_bench.clock import Clock, MonotonicClock, next_slot
from hil_bench.errors import ConfigError, LifecycleError
from hil_bench.types import Vector3

from .timing import TickTiming, TimeMode, TimingRecord

__all__ = ["FixedPeriodLoop", "LoopResult", "RunStopped", "StopReason", "Tick", "TickOutcome"]


class StopReason(Enum):
    """Why a run ended."""

    MAX_TICKS = "max_ticks"
    DURATION = "duration"
    STOP_CONDITION = "stop_condition"
    SUPERVISOR = "supervisor"
    INTERRUPTED = "interrupted"


class RunStopped(Exception):  # noqa: N818 -- control flow, not an error
    """Raised by the stop or control stage to end the run now (the supervisor does).

    The tick it is raised in is logged as the final one and no command is sent in
    it; :attr:`LoopResult.stopped` holds this exception.

    Attributes:
        reason: a machine-readable reason (``"feature_lost"``, ``"watchdog_stop"``, ...).
        message: one line for a person: what happened, after how long, which limit.
    """

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(f"{reason}: {message}")
        self.reason = reason
        self.message = message


@dataclass(slots=True)
class Tick:
    """What stages learn about the current tick (they never see the clock).

    Built every tick, so a plain slotted dataclass: a frozen one's ``__init__`` costs
    about 8 times as much (issue 16). Treat it as read-only.

    Attributes:
        index: ticks run before this one (0, 1, 2, ...).
        slot: deadline number; the deadline is ``slot * period_s`` after start.
        time_s: nominal time of the tick, ``slot * period_s``, s.
        period_s: the sampling period ``h``, s.
        dt_s: nominal time since the previous tick, s: ``h``, or a multiple
            of it after an overrun skipped deadlines.
    """

    index: int
    slot: int
    time_s: float
    period_s: float
    dt_s: float


@dataclass(slots=True)
class TickOutcome:
    """What happened in one tick, handed to ``on_tick`` (e.g. for a run log).

    Built every tick, so a plain slotted dataclass: a frozen one's ``__init__`` costs
    about 8 times as much (issue 16). Treat it as read-only.
    """

    tick: Tick
    observation: Observation
    command: Command | None
    timing: TickTiming
    final: bool = False  # True for the tick whose stop condition ended the run


DetectFn = Callable[[Observation, Tick], Observation]
ControlFn = Callable[[Observation, Tick], "Vector3 | None"]
StopFn = Callable[[Observation, Tick], bool]
TickHook = Callable[[TickOutcome], None]


@dataclass(frozen=True, slots=True)
class LoopResult:
    """How a run ended."""

    reason: StopReason
    ticks: int
    overruns: int
    skipped_deadlines: int
    record: TimingRecord
    last_observation: Observation | None
    stopped: RunStopped | None = None


def _pass_through(obs: Observation, tick: Tick) -> Observation:
    return obs


class FixedPeriodLoop:
    """Run ``control`` against ``driver`` every ``period_s`` seconds.

    Args:
        driver: an ACTIVE driver (the caller owns its lifecycle: ``with driver:``).
        control: ``(obs, tick) -> velocity_mm_s`` or ``None`` to send nothing.
        period_s: sampling period ``h``, s (> 0).
        mode: :class:`TimeMode`; LOCKSTEP needs ``driver.lockstep``.
        clock: real time source; default :class:`MonotonicClock`. Lockstep
            uses it only to time the stages.
        detect: ``(obs, tick) -> obs`` (frame -> px); default pass-through.
        stop: ``(obs, tick) -> bool``, checked after detect; True ends the run.
        on_tick: called with each :class:`TickOutcome` at the end of a tick.
        max_ticks: run at most this many ticks.
        duration_s: run the deadlines before ``duration_s`` (nominal time), s.
        keep_stamps: keep every tick's deadline and clock stamps in :attr:`record`
            (64 bytes a tick); False keeps only the slots, for a caller that logs the
            stage timings itself (``run_scenario``).
    """

    def __init__(
        self,
        driver: Driver,
        control: ControlFn,
        *,
        period_s: float,
        mode: TimeMode = TimeMode.LOCKSTEP,
        clock: Clock | None = None,
        detect: DetectFn | None = None,
        stop: StopFn | None = None,
        on_tick: TickHook | None = None,
        max_ticks: int | None = None,
        duration_s: float | None = None,
        keep_stamps: bool = True,
    ) -> None:
        if not (math.isfinite(period_s) and period_s > 0.0):
            raise ConfigError(f"period_s = {period_s!r}: must be finite and > 0")
        if max_ticks is not None and max_ticks < 0:
            raise ConfigError(f"max_ticks = {max_ticks!r}: must be >= 0")
        if duration_s is not None and not (math.isfinite(duration_s) and duration_s >= 0.0):
            raise ConfigError(f"duration_s = {duration_s!r}: must be finite and >= 0")
        if mode is TimeMode.LOCKSTEP and max_ticks is None and duration_s is None:
            raise ConfigError("a lockstep loop needs max_ticks or duration_s")
        if mode is TimeMode.LOCKSTEP and not driver.lockstep:
            raise ConfigError(f"a lockstep loop needs a lockstep driver; {driver!r} is not")
        self.driver = driver
        self.control = control
        self.period_s = period_s
        self.mode = mode
        self.clock: Clock = clock if clock is not None else MonotonicClock()
        self.detect = detect or _pass_through
        self.stop = stop
        self.on_tick = on_tick
        self.max_ticks = max_ticks
        self.slot_limit = None if duration_s is None else math.ceil(duration_s / period_s - 1e-9)
        self.keep_stamps = keep_stamps
        self.record = TimingRecord(period_s, mode, stamps=keep_stamps)
        self._last: Observation | None = None
        #: what stopped the run, when a stage raised :class:`RunStopped`
        self.stopped: RunStopped | None = None

    def run(self) -> LoopResult:
        """Run until a bound, the stop condition or Ctrl-C; see the module docstring.

        Raises:
            LifecycleError: the driver is not ACTIVE.
        """
        if self.driver.state is not DriverState.ACTIVE:
            raise LifecycleError(f"the loop needs an ACTIVE driver; {self.driver!r}")
        rec = self.record = TimingRecord(self.period_s, self.mode, stamps=self.keep_stamps)
        self._last = None
        self.stopped = None
        try:
            reason = self._run_ticks(rec)
        except KeyboardInterrupt:
            rec.truncate()
            reason = StopReason.INTERRUPTED
        return LoopResult(
            reason, len(rec), rec.overruns, rec.skipped_deadlines, rec, self._last, self.stopped
        )

    def _run_ticks(self, rec: TimingRecord) -> StopReason:
        """Run ticks until a bound or the stop condition; returns which."""
        h, clock, driver = self.period_s, self.clock, self.driver
        now, read, write, advance = clock.now_s, driver.read, driver.write, driver.advance
        detect, control, stop, on_tick = self.detect, self.control, self.stop, self.on_tick
        append = rec.append
        realtime = self.mode is TimeMode.REALTIME
        nan = math.nan
        seq0 = driver.last_command_seq + 1
        t0 = rec.t0_s = now()
        index, slot, prev_slot, prev_start = 0, 0, -1, nan
        while True:
            if self.max_ticks is not None and index >= self.max_ticks:
                return StopReason.MAX_TICKS
            if self.slot_limit is not None and slot >= self.slot_limit:
                return StopReason.DURATION
            deadline_s = slot * h
            start = (clock.wait_until_s(t0 + deadline_s) if realtime else now()) - t0
            dt_s = h if prev_slot < 0 else (slot - prev_slot) * h
            tick = Tick(index, slot, deadline_s, h, dt_s)
            obs = self._last = read()
            acquired = now() - t0
            obs = self._last = detect(obs, tick)
            detected = controlled = sent = now() - t0
            cmd: Command | None = None
            try:
                final = stop is not None and stop(obs, tick)
                if not final:
                    velocity_mm_s = control(obs, tick)
                    controlled = now() - t0
                    if velocity_mm_s is not None:
                        cmd = Command(
                            seq0 + index, velocity_mm_s, controlled if realtime else deadline_s
                        )
                        write(cmd)
                    sent = now() - t0
                    advance(h)
            except RunStopped as stopped:  # the supervisor ended the run in this tick
                self.stopped, final = stopped, True
            advanced = now() - t0
            period_s = start - prev_start
            timing = TickTiming(
                start_s=start,
                lateness_s=start - deadline_s if realtime else nan,
                period_s=period_s,
                period_error_s=period_s - dt_s if realtime else nan,
                acquire_s=acquired - start,
                detect_s=detected - acquired,
                control_s=controlled - detected,
                send_s=sent - controlled,
                advance_s=advanced - sent,
                skipped_before=max(slot - prev_slot - 1, 0) if prev_slot >= 0 else 0,
            )
            outcome = TickOutcome(tick, obs, cmd, timing, final)
            if on_tick is not None:
                on_tick(outcome)
            end = now() - t0
            stamps = (start, acquired, detected, controlled, sent, advanced, end)
            append(slot, deadline_s, stamps)
            if final:
                return StopReason.STOP_CONDITION if self.stopped is None else StopReason.SUPERVISOR
            index, prev_slot, prev_start = index + 1, slot, start
            if realtime:  # an overrun skips to the next deadline still ahead
                following = next_slot(slot, end, h)
                if following > slot + 1:
                    rec.overruns += 1
                    rec.skipped_deadlines += following - slot - 1
                slot = following
            else:
                slot += 1
