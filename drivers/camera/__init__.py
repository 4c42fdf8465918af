"""Camera frames across processes: the ``HBCF`` frame stream and the camera sources.

* :mod:`drivers.camera.stream` -- the wire format (pure encode/decode, a splitter);
* :mod:`drivers.camera.source` -- :class:`CameraSource`, :class:`FrameStreamSource`;
* :mod:`drivers.camera.video` -- :class:`VideoCaptureSource` (``cv2.VideoCapture``);
* :mod:`drivers.camera.publisher`, :mod:`drivers.camera.plant_camera` -- the plant
  server's side (listener, rendering per state report).

The marker colours a scenario gives the detector are the runner's
(:mod:`hil_bench.runner.markers`).
"""

from .source import CameraSource, FrameStreamSource, SourceFrame
from .video import VideoCaptureSource

__all__ = ["CameraSource", "FrameStreamSource", "SourceFrame", "VideoCaptureSource"]
