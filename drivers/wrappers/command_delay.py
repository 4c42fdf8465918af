"""Command delay: each command reaches the robot a fixed latency plus a jitter later."""

from __future__ import annotations

from ..types import Command, Observation
from .channel import CommandChannel
from .delay import DelayWrapper

__all__ = ["CommandDelay"]


class CommandDelay(DelayWrapper):
    """Delay each command by ``latency_s`` plus a delay drawn from ``[0, jitter_s]``.

    A delayed command is written to ``inner`` at the first ``read``, ``write`` or
    ``advance`` at or after it is due (in lockstep: at the advance of tick
    ``k + latency``, so it applies from then on). A jitter can make a command
    overtake an earlier one; the earlier one is then refused downstream (its
    ``seq`` does not increase) and counted as ``commands_refused_downstream``.
    Commands still in flight are forgotten on deactivate. In lockstep both
    durations must be whole samples. Arguments as
    :class:`~drivers.wrappers.delay.DelayWrapper`.
    """

    injects = ("commands_refused_downstream",)
    draws = "command_delay"

    def _setup(self) -> None:
        self._commands = CommandChannel(self.inner, self.injected)

    def _deactivate(self) -> None:
        self._commands.clear()
        self.inner.deactivate()

    def _write(self, cmd: Command) -> None:
        now, due = self._now_and_due()
        self._commands.send(cmd, due)
        self._commands.flush(now)

    def _read(self) -> Observation:
        self._commands.flush(self._time.now())
        return self.inner.read()

    def _advance(self, period_s: float) -> None:
        self._commands.flush(self._time.now())
        super()._advance(period_s)
