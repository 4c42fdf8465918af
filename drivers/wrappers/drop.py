"""Drops: a frame or a command lost on the way."""

from __future__ import annotations

from ..types import Command, Observation
from .rates import RateWrapper

__all__ = ["Drop"]


class Drop(RateWrapper):
    """Lose each frame with probability ``frame_rate``, each command with ``command_rate``.

    A read whose frame is lost delivers the last frame again (the camera
    channel's rule), with the robot state and truth of now; a lost command never
    reaches ``inner``. Counted as ``frames_dropped`` and ``commands_dropped``.
    Arguments as :class:`~drivers.wrappers.rates.RateWrapper`.
    """

    injects = ("frames_dropped", "commands_dropped")
    draws = "drop"

    def _read(self) -> Observation:
        captured = self.inner.read()
        if self._frame_chosen():
            self.injected["frames_dropped"] += 1
            return self._camera.again(captured)
        return self._camera.pass_on(captured)

    def _write(self, cmd: Command) -> None:
        if self._command_chosen():
            self.injected["commands_dropped"] += 1
            return
        self.inner.write(cmd)
