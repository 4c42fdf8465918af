"""Reorders: two consecutive frames or commands swapped on the way."""

from __future__ import annotations

from ..types import Command, Observation
from .channel import CommandChannel
from .rates import RateWrapper

__all__ = ["Reorder"]


class Reorder(RateWrapper):
    """Swap a frame (command) with the next one, with probability ``frame_rate`` (``command_rate``).

    A held-back frame arrives after its successor, at the next read: that read
    delivers it (the latest arrival, by the camera channel's rule) and the
    successor is superseded; the read it was held back from repeats the last
    frame (stale). A held-back command is written to ``inner`` after its
    successor and refused there (its ``seq`` does not increase), counted as
    ``commands_refused_downstream``; one still held on deactivate is forgotten.
    Counted as ``frames_reordered`` and ``commands_reordered``.
    Arguments as :class:`~drivers.wrappers.rates.RateWrapper`.
    """

    injects = ("frames_reordered", "commands_reordered", "commands_refused_downstream")
    draws = "reorder"

    def _setup(self) -> None:
        self._commands = CommandChannel(self.inner, self.injected)
        self._read_count = 0
        self._held_frame: tuple[Observation, float] | None = None
        self._held_command: Command | None = None

    def _deactivate(self) -> None:
        self._held_command = None
        self.inner.deactivate()

    def _read(self) -> Observation:
        captured = self.inner.read()
        self._read_count += 1
        now = float(self._read_count)
        if self._held_frame is not None:  # the held one takes this one's place, and v.v.
            held, held_due = self._held_frame
            self._held_frame = None
            self._camera.send(captured, held_due)
            self._camera.send(held, now)
        elif self._frame_chosen():
            self.injected["frames_reordered"] += 1
            self._held_frame = (captured, now)
        else:
            self._camera.send(captured, now)
        return self._camera.deliver(now, captured)

    def _write(self, cmd: Command) -> None:
        if self._held_command is not None:
            held, self._held_command = self._held_command, None
            self.inner.write(cmd)
            self._commands.forward(held)
        elif self._command_chosen():
            self.injected["commands_reordered"] += 1
            self._held_command = cmd
        else:
            self.inner.write(cmd)
