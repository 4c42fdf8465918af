"""A burst: for a window of time nothing gets through, either way."""

from __future__ import annotations

from ..types import Command, Observation
from .windows import WindowedWrapper

__all__ = ["Burst"]


class Burst(WindowedWrapper):
    """Inside a window no frame arrives and no command reaches the robot.

    Each read inside delivers the last frame again (``burst_reads``; before any
    frame, one with ``seq`` -1 and no features), with the robot state and truth of
    now; each command written inside is lost (``commands_dropped``). After the
    window the newest frame is delivered. Arguments as
    :class:`~drivers.wrappers.windows.WindowedWrapper`.
    """

    injects = ("burst_reads", "commands_dropped")

    def _read(self) -> Observation:
        captured = self.inner.read()
        if self.in_window():
            self.injected["burst_reads"] += 1
            return self._camera.again(captured)
        return self._camera.pass_on(captured)

    def _write(self, cmd: Command) -> None:
        if self.in_window():
            self.injected["commands_dropped"] += 1
            return
        self.inner.write(cmd)
