"""Camera delay: each frame arrives a fixed latency plus a random jitter after capture."""

from __future__ import annotations

from ..types import Observation
from .channel import CameraChannel
from .delay import DelayWrapper

__all__ = ["CameraDelay"]


class CameraDelay(DelayWrapper):
    """Delay the camera part of each observation by ``latency_s`` plus a jitter.

    A frame is captured (``inner`` is read) on every read; it arrives
    ``latency_s`` plus a delay drawn uniformly from ``[0, jitter_s]`` later and is
    delivered by the camera channel's rule (:mod:`drivers.wrappers.channel`): the
    robot state and truth are those of now. In lockstep both durations must be
    whole samples and the jitter is whole samples. Arguments as
    :class:`~drivers.wrappers.delay.DelayWrapper`.
    """

    draws = "camera_delay"

    def _setup(self) -> None:
        self._camera = CameraChannel()

    def _read(self) -> Observation:
        captured = self.inner.read()
        now, due = self._now_and_due()
        self._camera.send(captured, due)
        return self._camera.deliver(now, captured)
