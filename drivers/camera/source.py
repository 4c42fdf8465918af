"""Camera sources for the controller process: the plant server's frame stream, or a real camera.

A :class:`CameraSource` hands out the newest frame as ``(seq, capture_s,
frame)``: ``seq`` the camera's frame number, ``capture_s`` its capture time, s
(the plant's time for :class:`FrameStreamSource`; the controller's monotonic
clock for :class:`~drivers.camera.video.VideoCaptureSource`), ``frame`` an
(H, W, 3) uint8 RGB array. ``read`` never blocks for long (``timeout_s``, 0 by
default) and returns None when there is no new frame yet.

:class:`FrameStreamSource` connects to the plant server's camera port (see
``docs/protocol.md``, "The camera stream"); a reader thread decodes frames and
keeps only the newest. A bad frame (garbled or truncated header, payload that
does not decode) is never handed out: it is counted in :attr:`errors` (and
:attr:`last_error` says why), and the reader resynchronises on the next frame.
Its link errors name the stream's ``host:port``: a refused connect, and a read
once the stream has ended (the server closed it, a reset) with no frame left to
hand out, are a :class:`LinkError`; a lockstep ``read_at`` whose frame does not
come within its timeout is a :class:`LinkTimeoutError`.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Protocol, runtime_checkable

from drivers.tcp import close_tcp, connect_tcp
from hil_bench.errors import LinkError, LinkTimeoutError, ProtocolError
from hil_bench.types import FrameU8

from .stream import Frame, FrameError, FrameSplitter

__all__ = ["CameraSource", "FrameStreamSource", "SourceFrame"]

SourceFrame = tuple[int, float, FrameU8]
"""``(seq, capture_s, frame)``: frame number, capture time (s), (H, W, 3) uint8 RGB."""


@runtime_checkable
class CameraSource(Protocol):
    """The newest camera frame, or None; :meth:`close` releases the camera."""

    def read(self, timeout_s: float = 0.0) -> SourceFrame | None:
        """The newest frame not yet returned, waiting up to ``timeout_s``; None if none."""
        ...

    def close(self) -> None:
        """Release the camera (idempotent)."""
        ...


class FrameStreamSource:
    """The plant server's camera stream (``HBCF`` frames over TCP).

    Args:
        host, port: the server's camera port.
        connect_timeout_s: how long to try to connect, s.
        clock: monotonic seconds (for the wait deadlines).

    Raises:
        LinkError: the connection is refused or not made within ``connect_timeout_s``.
    """

    def __init__(
        self,
        host: str,
        port: int,
        *,
        connect_timeout_s: float = 5.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self._clock = clock
        #: ``host:port`` of the stream, for messages
        self.peer = f"{host}:{port}"
        self._sock = connect_tcp(host, port, connect_timeout_s, "camera stream")
        self._sock.settimeout(None)
        self._cond = threading.Condition()
        self._newest: Frame | None = None
        self._returned_seq: int | None = None
        self._refused_pending = 0  # frames refused since read_at last returned
        self._closed = False
        #: bad frames refused, by what was wrong ("header", "payload", "truncated")
        self.errors: dict[str, int] = {}
        self.last_error: str = ""
        self.frames = 0  # good frames received
        #: why the stream ended (EOF, reset), "" while it runs
        self.ended = ""
        self._reader = threading.Thread(target=self._read_loop, name="camera-stream", daemon=True)
        self._reader.start()

    # -- the reader thread -------------------------------------------------------------
    def _refuse(self, kind: str, text: str) -> None:
        self.errors[kind] = self.errors.get(kind, 0) + 1
        self.last_error = text
        self._refused_pending += 1

    def _read_loop(self) -> None:
        splitter = FrameSplitter()
        why = "the server closed it"
        try:
            while True:
                count = self._sock.recv_into(splitter.read_buffer())  # (into the frame)
                if not count:
                    break
                for item in splitter.commit(count):
                    with self._cond:
                        if isinstance(item, ProtocolError):
                            part = item.part if isinstance(item, FrameError) else "header"
                            self._refuse(part, str(item))
                        else:
                            self._newest = item
                            self.frames += 1
                        self._cond.notify_all()
        except OSError as exc:
            why = f"{exc}"
        except Exception as exc:  # (a frame too big to hold, say): the stream ends, said why
            why = f"{type(exc).__name__}: {exc}"
        with self._cond:
            if splitter.pending_bytes:
                self._refuse(
                    "truncated",
                    f"the stream ended inside a frame ({splitter.pending_bytes} bytes held)",
                )
            self.ended = why
            self._cond.notify_all()

    # -- reading -----------------------------------------------------------------------
    def _wait(self, ready: Callable[[Frame | None], bool], timeout_s: float) -> Frame | None:
        deadline = self._clock() + timeout_s
        with self._cond:
            while not ready(self._newest):
                left_s = deadline - self._clock()
                if left_s <= 0.0 or self.ended:
                    return None
                self._cond.wait(left_s)
            return self._newest

    def read(self, timeout_s: float = 0.0) -> SourceFrame | None:
        """The newest frame not yet returned, waiting up to ``timeout_s`` s; None if none.

        Raises:
            LinkError: the stream has ended (or was closed) and every frame was handed out.
        """

        def fresh(f: Frame | None) -> bool:
            return f is not None and f.header.seq != self._returned_seq

        frame = self._wait(fresh, timeout_s)
        if frame is None:
            self._raise_if_ended()
            return None
        return self._hand_out(frame)

    def read_at(self, capture_s: float, timeout_s: float) -> SourceFrame | None:
        """The newest frame captured at ``capture_s`` or later (lockstep: this step's frame).

        Waits up to ``timeout_s`` s; None if a bad frame was refused since the last
        ``read_at`` (it was this step's: the server sends one frame per step), so a
        lockstep read never waits out its timeout for it.

        Raises:
            LinkError: the stream ended (or was closed) before the frame came.
            LinkTimeoutError: no such frame and no refused one within ``timeout_s``.
        """

        def due(f: Frame | None) -> bool:  # or give up: the step's frame was refused
            return (f is not None and f.header.capture_s >= capture_s) or self._refused_pending > 0

        frame = self._wait(due, timeout_s)
        with self._cond:
            refused, self._refused_pending = self._refused_pending, 0
        if frame is not None and frame.header.capture_s >= capture_s:
            return self._hand_out(frame)
        if refused:
            return None
        self._raise_if_ended()
        raise LinkTimeoutError(
            f"the camera stream {self.peer} sent no frame captured at {capture_s} s"
            f" or later within {timeout_s} s"
        )

    def _raise_if_ended(self) -> None:
        if self._closed:
            raise LinkError(f"the camera stream {self.peer} is closed")
        if self.ended:
            raise LinkError(f"the camera stream {self.peer} ended: {self.ended}")

    def _hand_out(self, frame: Frame) -> SourceFrame:
        self._returned_seq = frame.header.seq
        return frame.header.seq, frame.header.capture_s, frame.pixels

    def close(self) -> None:
        """Close the stream and stop the reader (idempotent)."""
        if self._closed:
            return
        self._closed = True
        close_tcp(self._sock)
        self._reader.join(timeout=2.0)
