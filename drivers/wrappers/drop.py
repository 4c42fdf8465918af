"""Drops: a frame or a command lost on the way."""

from __future__ import annotations

from ..base import Driver
from ..types import Command, Observation
from .base import DriverWrapper
from .channel import CameraChannel
from .draws import chance, check_rate, stream

__all__ = ["Drop"]


class Drop(DriverWrapper):
    """Lose each frame with probability ``frame_rate``, each command with ``command_rate``.

    A read whose frame is lost delivers the last frame again (the camera
    channel's rule), with the robot state and truth of now; a lost command never
    reaches ``inner``. Counted as ``frames_dropped`` and ``commands_dropped``.

    Args:
        inner: the wrapped driver.
        frame_rate: probability a frame is lost, in [0, 1].
        command_rate: probability a command is lost, in [0, 1].
        seed: seed of the draws (one generator per channel).
    """

    injects = ("frames_dropped", "commands_dropped")

    def __init__(
        self, inner: Driver, *, frame_rate: float = 0.0, command_rate: float = 0.0, seed: int = 0
    ) -> None:
        super().__init__(inner)
        self._frame_rate = check_rate(self.name, "frame_rate", frame_rate)
        self._command_rate = check_rate(self.name, "command_rate", command_rate)
        self._frame_rng = stream(seed, "drop/frames")
        self._command_rng = stream(seed, "drop/commands")
        self._camera = CameraChannel()

    def _read(self) -> Observation:
        captured = self.inner.read()
        if chance(self._frame_rng, self._frame_rate):
            self.injected["frames_dropped"] += 1
            return self._camera.again(captured)
        return self._camera.pass_on(captured)

    def _write(self, cmd: Command) -> None:
        if chance(self._command_rng, self._command_rate):
            self.injected["commands_dropped"] += 1
            return
        self.inner.write(cmd)
