"""Duplicates: a frame or a command delivered twice."""

from __future__ import annotations

from ..base import Driver
from ..types import Command, Observation
from .base import DriverWrapper
from .channel import CameraChannel, CommandChannel
from .draws import chance, check_rate, stream

__all__ = ["Duplicate"]


class Duplicate(DriverWrapper):
    """Deliver each frame twice with probability ``frame_rate``, each command with ``command_rate``.

    A duplicated frame arrives again with the next one and supersedes it (the
    camera channel's rule, ``rank`` 1): the next read repeats it, and the base
    counts that read stale. A duplicated command is written to ``inner`` twice in
    a row; the second is refused there (its ``seq`` does not increase) and counted
    as ``commands_refused_downstream``. Counted as ``frames_duplicated`` and
    ``commands_duplicated``. Time here is reads, so "the next one" is the next
    read in lockstep and in real time alike.

    Args:
        inner: the wrapped driver.
        frame_rate: probability a frame is duplicated, in [0, 1].
        command_rate: probability a command is duplicated, in [0, 1].
        seed: seed of the draws (one generator per channel).
    """

    injects = ("frames_duplicated", "commands_duplicated", "commands_refused_downstream")

    def __init__(
        self, inner: Driver, *, frame_rate: float = 0.0, command_rate: float = 0.0, seed: int = 0
    ) -> None:
        super().__init__(inner)
        self._frame_rate = check_rate(self.name, "frame_rate", frame_rate)
        self._command_rate = check_rate(self.name, "command_rate", command_rate)
        self._frame_rng = stream(seed, "duplicate/frames")
        self._command_rng = stream(seed, "duplicate/commands")
        self._camera = CameraChannel()
        self._commands = CommandChannel(inner, self.injected)
        self._read_count = 0

    def _read(self) -> Observation:
        captured = self.inner.read()
        self._read_count += 1
        now = float(self._read_count)
        self._camera.send(captured, now)
        if chance(self._frame_rng, self._frame_rate):
            self.injected["frames_duplicated"] += 1
            self._camera.send(captured, now + 1.0, rank=1)
        return self._camera.deliver(now, captured)

    def _write(self, cmd: Command) -> None:
        self.inner.write(cmd)
        if chance(self._command_rng, self._command_rate):
            self.injected["commands_duplicated"] += 1
            self._commands.forward(cmd)
