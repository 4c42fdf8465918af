"""Fault and delay injection: a thin wrapper around any driver (like Gymnasium's wrappers).

:class:`FaultyDriver` sits between the loop and a real driver and injects, on the
two channels a real cell has:

* the **camera channel** (the image features and frame of an observation, with its
  ``seq`` and capture ``stamp_s``): a fixed latency, a random jitter, frame drops,
  duplicated and reordered frames, frozen-camera windows (the same frame again)
  and bursts (nothing arrives);
* the **command channel** (velocity set-points to the robot): a fixed latency, a
  random jitter, command drops, duplicated and reordered commands, and bursts
  (nothing gets through).

The robot state (``robot_state``) and the simulation's ground truth (``truth``)
of each observation are always the current ones: the robot's own link is not the
camera's. A frame is captured (the inner driver is read) every tick, so a
lockstep plant and its noise advance exactly as without faults.

Time: in lockstep every delay is a whole number of samples and each tick is one
sample (counted by ``advance``); in real time delays are in seconds on the
injected monotonic clock, and a delayed message is delivered at the first
``read``/``write``/``advance`` call after it is due (so the loop's period is the
resolution). Jitter draws a delay uniformly from ``[0, jitter]`` (whole samples in
lockstep) from a seeded generator; every random draw uses that one generator, so
a run is deterministic for a seed.

Delivery rule on the camera channel: each read delivers the newest frame among
those that arrived since the last read (older ones arriving with it are
superseded); if none arrived, the last delivered frame is delivered again —
the base driver then counts it stale and the controller holds.

What was injected is counted in :attr:`FaultyDriver.injected`; what it did is
measured independently by the timing report (stale observations, lost commands).
"""

from __future__ import annotations

import dataclasses
import random
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from hil_bench.errors import ConfigError, LimitError
from hil_bench.scenarios.schema import FaultsSpec

from .base import Driver
from .types import Command, Observation


@dataclass
class InjectedCounts:
    """What the wrapper injected (counted when it acts, not when its effect is seen)."""

    frames_dropped: int = 0
    frames_duplicated: int = 0
    frames_reordered: int = 0
    frozen_reads: int = 0
    burst_reads: int = 0
    commands_dropped: int = 0
    commands_duplicated: int = 0
    commands_reordered: int = 0
    commands_refused_downstream: int = 0

    def as_dict(self) -> dict[str, int]:
        """The counts as a plain dict (for JSON)."""
        return dataclasses.asdict(self)


@dataclass(order=True)
class _Pending:
    """A message in flight: delivered when ``due``; among those due, the greatest wins."""

    due: float
    rank: int  # 1 for a duplicate: it arrives first and supersedes what comes with it
    order: int
    item: Any = dataclasses.field(compare=False)


class FaultyDriver(Driver):
    """Wrap ``inner`` and inject the faults of ``faults``.

    Args:
        inner: the driver that talks to the plant (UNCONFIGURED; the wrapper owns it).
        faults: what to inject.
        period_s: the loop's sampling period, s (converts samples and seconds).
        seed: seed of the random draws (``faults.seed`` wins when set).
        clock: monotonic seconds, real-time mode only (injectable).
    """

    def __init__(
        self,
        inner: Driver,
        faults: FaultsSpec,
        *,
        period_s: float,
        seed: int = 0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        super().__init__()
        self.inner = inner
        self.name = f"faulty({inner.name})"
        self.faults = faults
        self.period_s = period_s
        self._lockstep = inner.lockstep
        self._rng = random.Random(faults.seed if faults.seed is not None else seed)
        self._clock = clock
        self.injected = InjectedCounts()
        self._tick = 0
        self._t0 = 0.0
        self._order = 0
        try:
            self._camera_delay = self._span(faults.camera_latency)
            self._camera_jitter = self._span(faults.camera_jitter)
            self._command_delay = self._span(faults.command_latency)
            self._command_jitter = self._span(faults.command_jitter)
            self._freeze = [(self._span(w.start), self._span(w.length)) for w in faults.freeze]
            self._burst = [(self._span(w.start), self._span(w.length)) for w in faults.burst]
        except ValueError as exc:
            raise ConfigError(f"faults: {exc}") from None
        self._frames: list[_Pending] = []
        self._commands: list[_Pending] = []
        self._delivered: Observation | None = None
        self._held_back_frame: _Pending | None = None
        self._held_back_command: _Pending | None = None

    @property
    def lockstep(self) -> bool:
        """As the inner driver."""
        return self._lockstep

    @property
    def last_latency_s(self) -> float | None:
        """The inner driver's own command-to-application latency, when it measures one."""
        value = getattr(self.inner, "last_latency_s", None)
        return value if isinstance(value, float) else None

    # -- time --------------------------------------------------------------------------------
    def _span(self, duration: Any) -> float:
        """A duration in this mode's unit: samples (lockstep) or seconds (real time)."""
        if self._lockstep:
            return float(duration.samples(self.period_s))
        return float(duration.seconds(self.period_s))

    def _now(self) -> float:
        return float(self._tick) if self._lockstep else self._clock() - self._t0

    def _draw(self, jitter: float) -> float:
        if jitter <= 0.0:
            return 0.0
        if self._lockstep:
            return float(self._rng.randint(0, int(jitter)))
        return self._rng.uniform(0.0, jitter)

    def _in(self, windows: list[tuple[float, float]], now: float) -> bool:
        return any(start <= now < start + length for start, length in windows)

    def _chance(self, rate: float) -> bool:
        return rate > 0.0 and self._rng.random() < rate

    # -- lifecycle ----------------------------------------------------------------------------
    def _configure(self) -> None:
        self.inner.configure()

    def _activate(self) -> None:
        self.inner.activate()
        self._t0 = self._clock()

    def _deactivate(self) -> None:
        self._commands.clear()
        self._held_back_command = None
        self.inner.deactivate()

    def _close(self) -> None:
        self.inner.close()

    # -- camera channel ----------------------------------------------------------------------
    def _read(self) -> Observation:
        self._flush_commands()
        now = self._now()
        captured = self.inner.read()
        self._enqueue_frame(captured, now)
        if self._in(self._burst, now):
            self.injected.burst_reads += 1
            return self._again(captured)
        if self._in(self._freeze, now) and self._delivered is not None:
            self.injected.frozen_reads += 1
            return self._again(captured)
        arrived = [p for p in self._frames if p.due <= now + 1e-9]
        if not arrived:
            return self._again(captured)
        self._frames = [p for p in self._frames if p.due > now + 1e-9]
        frame: Observation = max(arrived).item
        self._delivered = frame
        return self._current(frame, captured)

    def _enqueue_frame(self, captured: Observation, now: float) -> None:
        faults = self.faults
        if self._chance(faults.frame_drop_rate):
            self.injected.frames_dropped += 1
            return
        due = now + self._camera_delay + self._draw(self._camera_jitter)
        pending = _Pending(due, 0, self._next_order(), captured)
        if self._held_back_frame is not None:  # deliver the held-back one after this one
            held, self._held_back_frame = self._held_back_frame, None
            held.due, pending.due = pending.due, held.due
            held.order, pending.order = pending.order, held.order
            self._frames.append(held)
        elif self._chance(faults.reorder_rate):
            self.injected.frames_reordered += 1
            self._held_back_frame = pending
            return
        self._frames.append(pending)
        if self._chance(faults.duplicate_rate):
            self.injected.frames_duplicated += 1
            one_period = 1.0 if self._lockstep else self.period_s
            self._frames.append(_Pending(due + one_period, 1, self._next_order(), captured))

    def _again(self, captured: Observation) -> Observation:
        if self._delivered is None:  # nothing delivered yet: no features at all
            self._delivered = dataclasses.replace(
                captured, seq=-1, hand_px=None, target_px=None, frame=None
            )
        return self._current(self._delivered, captured)

    @staticmethod
    def _current(frame: Observation, captured: Observation) -> Observation:
        """The camera part of ``frame`` with the robot state and truth of now."""
        return dataclasses.replace(frame, robot_state=captured.robot_state, truth=captured.truth)

    # -- command channel ---------------------------------------------------------------------
    def _write(self, cmd: Command) -> None:
        now = self._now()
        faults = self.faults
        if self._in(self._burst, now) or self._chance(faults.command_drop_rate):
            self.injected.commands_dropped += 1
        else:
            due = now + self._command_delay + self._draw(self._command_jitter)
            pending = _Pending(due, 0, self._next_order(), cmd)
            if self._held_back_command is not None:
                held, self._held_back_command = self._held_back_command, None
                held.due, pending.due = pending.due, held.due
                held.order, pending.order = pending.order, held.order
                self._commands.append(held)
                self._commands.append(pending)
            elif self._chance(faults.reorder_rate):
                self.injected.commands_reordered += 1
                self._held_back_command = pending
            else:
                self._commands.append(pending)
                if self._chance(faults.duplicate_rate):
                    self.injected.commands_duplicated += 1
                    self._commands.append(_Pending(due, 0, self._next_order(), cmd))
        self._flush_commands()

    def _flush_commands(self) -> None:
        now = self._now()
        due = sorted(p for p in self._commands if p.due <= now + 1e-9)
        if not due:
            return
        self._commands = [p for p in self._commands if p.due > now + 1e-9]
        for pending in due:
            try:
                self.inner.write(pending.item)
            except LimitError:  # a duplicate or an overtaken command: the robot refuses it
                self.injected.commands_refused_downstream += 1

    def _advance(self, period_s: float) -> None:
        self._flush_commands()
        self.inner.advance(period_s)
        self._tick += 1

    def _next_order(self) -> int:
        self._order += 1
        return self._order
