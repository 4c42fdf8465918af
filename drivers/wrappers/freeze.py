"""A frozen camera: the same frame again for a window of time."""

from __future__ import annotations

from ..types import Observation
from .windows import WindowedWrapper

__all__ = ["Freeze"]


class Freeze(WindowedWrapper):
    """Inside a window, each read delivers the last frame again (``frozen_reads``).

    Only once a frame has been delivered: a window that opens before the first
    read passes observations on until then. The robot state and truth are those
    of now; commands pass. After the window the newest frame is delivered.
    Arguments as :class:`~drivers.wrappers.windows.WindowedWrapper`.
    """

    injects = ("frozen_reads",)

    def _read(self) -> Observation:
        captured = self.inner.read()
        if self._camera.delivered is not None and self.in_window():
            self.injected["frozen_reads"] += 1
            return self._camera.again(captured)
        return self._camera.pass_on(captured)
