"""A driver's camera: the ``?camera=...`` URI option, its source, the frame for each read.

Option values (``socket://HOST:PORT?camera=...``):

* ``stream`` -- the plant server's camera stream on ``PORT + 1`` (the port
  ``hil-bench plant --camera-port`` is given by convention);
* ``stream:CPORT`` -- the camera stream on ``HOST:CPORT`` (the port the plant
  server announces: ``camera stream HBCF/1 listening on HOST:CPORT``);
* ``video:0`` / ``video:/path/file.mp4`` -- ``cv2.VideoCapture`` (a device
  index or a file), a real camera next to a real robot.

:class:`CameraFeed` picks the frame for each of the driver's reads: in
lockstep, the frame captured at the state's plant time (the step just made,
deterministic); otherwise the newest frame, or the previous one again if no
newer frame has arrived (a camera slower than the loop repeats its frame, with
its capture time, rather than dropping the sample). A stream that cannot be
opened or has ended raises :class:`~hil_bench.errors.LinkError`, a lockstep
frame that does not come within ``timeout_s`` :class:`~hil_bench.errors.LinkTimeoutError`
(both from :class:`~drivers.camera.source.FrameStreamSource`, naming its ``host:port``).
"""

from __future__ import annotations

from dataclasses import dataclass

from hil_bench.errors import ConfigError

from .source import CameraSource, FrameStreamSource, SourceFrame
from .video import VideoCaptureSource, parse_video_target

__all__ = [
    "ANALYTIC_PROJECTION",
    "CAMERA_MODES",
    "FRAME_MODES",
    "IN_PROCESS_RENDER",
    "CameraFeed",
    "CameraOption",
    "parse_camera_option",
]

CAMERA_MODES = {
    None: "features (smart camera)",
    "stream": "frames over TCP",
    "video": "video capture",
}
"""What a run log's ``camera_mode`` says, by camera option kind."""

ANALYTIC_PROJECTION = "analytic projection"
"""``camera_mode`` of a simulation that projects the markers through the camera model."""

IN_PROCESS_RENDER = "in-process render"
"""``camera_mode`` of a simulation that renders frames and detects the markers in them."""

FRAME_MODES = frozenset({IN_PROCESS_RENDER, CAMERA_MODES["stream"], CAMERA_MODES["video"]})
"""The camera modes whose observations come from frames (drawn, streamed or captured)."""


@dataclass(frozen=True, slots=True)
class CameraOption:
    """A parsed ``camera=`` option: ``kind`` "stream" (``port``) or "video" (``target``)."""

    kind: str
    port: int | None = None
    target: int | str | None = None

    @property
    def mode(self) -> str:
        """The run log's ``camera_mode``."""
        return CAMERA_MODES[self.kind]


def parse_camera_option(text: str) -> CameraOption:
    """``stream``, ``stream:PORT``, ``video:INDEX`` or ``video:PATH``; ConfigError otherwise."""
    kind, _, rest = text.partition(":")
    if kind == "stream":
        if not rest:
            return CameraOption("stream")
        if rest.isdigit() and 0 < int(rest) < 65536:
            return CameraOption("stream", port=int(rest))
        raise ConfigError(f"camera={text!r}: expected stream or stream:PORT (1..65535)")
    if kind == "video" and rest:
        return CameraOption("video", target=parse_video_target(rest))
    raise ConfigError(f"camera={text!r}: expected stream, stream:PORT, video:INDEX or video:PATH")


class CameraFeed:
    """The source of one driver, and the frame each read gets.

    Args:
        option: the parsed ``camera=`` option.
        host, control_port: the plant server (``stream`` without a port uses control_port + 1).
        timeout_s: lockstep: longest wait for the step's frame, s (also the connect timeout).

    Raises:
        LinkError: the camera stream cannot be connected to.
        ConfigError: the video camera cannot be opened.
    """

    def __init__(
        self, option: CameraOption, host: str, control_port: int, *, timeout_s: float = 5.0
    ) -> None:
        self.option = option
        self.timeout_s = timeout_s
        self.source: CameraSource
        if option.kind == "stream":
            port = option.port if option.port is not None else control_port + 1
            self.source = FrameStreamSource(host, port, connect_timeout_s=timeout_s)
        else:
            assert option.target is not None
            self.source = VideoCaptureSource(option.target)
        self._last: SourceFrame | None = None
        #: reads that got no frame (none yet, or the step's frame was refused as bad)
        self.misses = 0

    @property
    def errors(self) -> dict[str, int]:
        """Bad frames the stream refused, by kind (empty for a video source)."""
        return dict(getattr(self.source, "errors", {}))

    def frame_for(self, plant_time_s: float, *, lockstep: bool) -> SourceFrame | None:
        """The frame for a read of the state at ``plant_time_s`` (see the module docstring).

        Raises:
            LinkError: the camera stream has ended.
            LinkTimeoutError: lockstep: the step's frame did not come within ``timeout_s``.
        """
        got: SourceFrame | None
        if lockstep and isinstance(self.source, FrameStreamSource):
            got = self.source.read_at(plant_time_s, self.timeout_s)
            if got is None:
                self.misses += 1
            return got
        got = self.source.read(0.0)
        if got is None:
            if self._last is None:
                self.misses += 1
            return self._last
        self._last = got
        return got

    def close(self) -> None:
        """Release the source."""
        self.source.close()
