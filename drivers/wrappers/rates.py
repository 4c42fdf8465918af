"""The base of the wrappers that act on a share of the frames and commands (drop, duplicate,
reorder)."""

from __future__ import annotations

from typing import ClassVar

from ..base import Driver
from .base import DriverWrapper
from .channel import CameraChannel
from .draws import chance, check_rate, stream

__all__ = ["RateWrapper"]


class RateWrapper(DriverWrapper):
    """A wrapper that acts on each frame with probability ``frame_rate`` and on each
    command with ``command_rate``, drawing from one generator per channel.

    Args:
        inner: the wrapped driver.
        frame_rate: probability the wrapper acts on a frame, in [0, 1].
        command_rate: probability the wrapper acts on a command, in [0, 1].
        seed: seed of the draws (one generator per channel).
    """

    #: the prefix of the draws' names: ``"<draws>/frames"`` and ``"<draws>/commands"``
    draws: ClassVar[str]

    def __init__(
        self, inner: Driver, *, frame_rate: float = 0.0, command_rate: float = 0.0, seed: int = 0
    ) -> None:
        super().__init__(inner)
        self._frame_rate = check_rate(self.name, "frame_rate", frame_rate)
        self._command_rate = check_rate(self.name, "command_rate", command_rate)
        self._frame_rng = stream(seed, f"{self.draws}/frames")
        self._command_rng = stream(seed, f"{self.draws}/commands")
        self._camera = CameraChannel()
        self._setup()

    def _setup(self) -> None:
        """Make what this wrapper keeps besides the camera channel (the last step of
        ``__init__``). Default: nothing."""
        return None

    def _frame_chosen(self) -> bool:
        """Whether to act on this frame (a draw, unless ``frame_rate`` is 0)."""
        return chance(self._frame_rng, self._frame_rate)

    def _command_chosen(self) -> bool:
        """Whether to act on this command (a draw, unless ``command_rate`` is 0)."""
        return chance(self._command_rng, self._command_rate)
