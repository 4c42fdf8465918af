"""Command delay: each command reaches the robot a fixed latency plus a jitter later."""

from __future__ import annotations

import time
from collections.abc import Callable

from ..base import Driver
from ..types import Command, Observation
from .base import DriverWrapper
from .channel import CommandChannel
from .draws import stream
from .timebase import Timebase

__all__ = ["CommandDelay"]


class CommandDelay(DriverWrapper):
    """Delay each command by ``latency_s`` plus a delay drawn from ``[0, jitter_s]``.

    A delayed command is written to ``inner`` at the first ``read``, ``write`` or
    ``advance`` at or after it is due (in lockstep: at the advance of tick
    ``k + latency``, so it applies from then on). A jitter can make a command
    overtake an earlier one; the earlier one is then refused downstream (its
    ``seq`` does not increase) and counted as ``commands_refused_downstream``.
    Commands still in flight are forgotten on deactivate. In lockstep both
    durations must be whole samples.

    Args:
        inner: the wrapped driver.
        latency_s: fixed delay, s (>= 0).
        jitter_s: largest extra delay, s (>= 0).
        period_s: the loop's sampling period, s.
        seed: seed of the jitter draws.
        clock: monotonic seconds, real time only.
    """

    injects = ("commands_refused_downstream",)

    def __init__(
        self,
        inner: Driver,
        *,
        latency_s: float = 0.0,
        jitter_s: float = 0.0,
        period_s: float,
        seed: int = 0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        super().__init__(inner)
        self._time = Timebase(self.name, lockstep=inner.lockstep, period_s=period_s, clock=clock)
        self._latency = self._time.span("latency_s", latency_s)
        self._jitter = self._time.span("jitter_s", jitter_s)
        self._rng = stream(seed, "command_delay")
        self._commands = CommandChannel(inner, self.injected)

    def _deactivate(self) -> None:
        self._commands.clear()
        self.inner.deactivate()

    def _write(self, cmd: Command) -> None:
        now = self._time.now()
        delay = self._latency + self._time.jitter(self._rng, self._jitter)
        self._commands.send(cmd, now + delay)
        self._commands.flush(now)

    def _read(self) -> Observation:
        self._commands.flush(self._time.now())
        return self.inner.read()

    def _advance(self, period_s: float) -> None:
        self._commands.flush(self._time.now())
        self.inner.advance(period_s)
        self._time.tick()
