"""A real camera (or a video file) through ``cv2.VideoCapture``, as a :class:`CameraSource`.

``VideoCaptureSource(0)`` opens camera device 0 (``/dev/video0`` on Linux);
``VideoCaptureSource("/path/file.mp4")`` a video file (tests, replays). Frames
come out RGB (OpenCV delivers BGR), numbered from 0, stamped with the
controller's monotonic clock at the moment the frame was grabbed, s (a real
camera has no plant time). A device is asked for a one-frame buffer so a read
gets a recent frame, not one queued seconds ago.

``read`` grabs the next frame: for a device that waits for the camera's next
frame (at most one frame period); for a file it is the next frame of the file,
and None once the file is exhausted (:attr:`exhausted`).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from hil_bench.errors import ConfigError

from .source import SourceFrame

__all__ = ["VideoCaptureSource", "parse_video_target"]


def parse_video_target(text: str) -> int | str:
    """``"0"`` -> device index 0; anything else is a path or an OpenCV URL."""
    return int(text) if text.isdigit() else text


class VideoCaptureSource:
    """Frames of a camera device or a video file, RGB.

    Args:
        target: device index (int) or a file path / URL (str).
        width_px, height_px: ask a device for this frame size (None: its default).
        clock: monotonic seconds, the capture stamps.
    """

    def __init__(
        self,
        target: int | str,
        *,
        width_px: int | None = None,
        height_px: int | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        import cv2  # (when a camera is opened: an analytic run never loads OpenCV)

        self.target = target
        self._clock = clock
        self._capture = cv2.VideoCapture(target)
        if not self._capture.isOpened():
            self._capture.release()
            raise ConfigError(f"cannot open the camera {target!r} with cv2.VideoCapture")
        if isinstance(target, int):
            self._capture.set(cv2.CAP_PROP_BUFFERSIZE, 1)
            if width_px is not None:
                self._capture.set(cv2.CAP_PROP_FRAME_WIDTH, width_px)
            if height_px is not None:
                self._capture.set(cv2.CAP_PROP_FRAME_HEIGHT, height_px)
        self._seq = -1
        self._closed = False
        #: True once a file has no more frames (or a device stopped delivering)
        self.exhausted = False
        #: reads that returned no frame
        self.failed_reads = 0

    def read(self, timeout_s: float = 0.0) -> SourceFrame | None:
        """The next frame as ``(seq, capture_s, rgb)``; None at the end or on a failed grab.

        ``timeout_s`` is not used: a grab waits at most one camera frame period.
        """
        if self._closed or self.exhausted:
            return None
        ok, bgr = self._capture.read()
        if not ok or bgr is None:
            self.failed_reads += 1
            self.exhausted = True
            return None
        capture_s = self._clock()
        pixels = np.asarray(bgr, dtype=np.uint8)
        if pixels.ndim != 3 or pixels.shape[2] != 3:
            self.failed_reads += 1
            return None
        self._seq += 1
        return self._seq, capture_s, np.ascontiguousarray(pixels[:, :, ::-1])

    def close(self) -> None:
        """Release the camera (idempotent)."""
        if not self._closed:
            self._closed = True
            self._capture.release()
