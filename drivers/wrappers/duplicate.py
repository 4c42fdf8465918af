"""Duplicates: a frame or a command delivered twice."""

from __future__ import annotations

from ..types import Command, Observation
from .channel import CommandChannel
from .rates import RateWrapper

__all__ = ["Duplicate"]


class Duplicate(RateWrapper):
    """Deliver each frame twice with probability ``frame_rate``, each command with ``command_rate``.

    A duplicated frame arrives again with the next one and supersedes it (the
    camera channel's rule, ``rank`` 1): the next read repeats it, and the base
    counts that read stale. A duplicated command is written to ``inner`` twice in
    a row; the second is refused there (its ``seq`` does not increase) and counted
    as ``commands_refused_downstream``. Counted as ``frames_duplicated`` and
    ``commands_duplicated``. Time here is reads, so "the next one" is the next
    read in lockstep and in real time alike.
    Arguments as :class:`~drivers.wrappers.rates.RateWrapper`.
    """

    injects = ("frames_duplicated", "commands_duplicated", "commands_refused_downstream")
    draws = "duplicate"

    def _setup(self) -> None:
        self._commands = CommandChannel(self.inner, self.injected)
        self._read_count = 0

    def _read(self) -> Observation:
        captured = self.inner.read()
        self._read_count += 1
        now = float(self._read_count)
        self._camera.send(captured, now)
        if self._frame_chosen():
            self.injected["frames_duplicated"] += 1
            self._camera.send(captured, now + 1.0, rank=1)
        return self._camera.deliver(now, captured)

    def _write(self, cmd: Command) -> None:
        self.inner.write(cmd)
        if self._command_chosen():
            self.injected["commands_duplicated"] += 1
            self._commands.forward(cmd)
