"""The plant server's virtual camera on the camera stream: render, stamp, send.

The socket server calls :meth:`PlantCamera.report` with every state report it
makes (under the core's lock): the reply to STEP and to ``STATE?`` (lockstep
and on request: always a frame) and each real-time servo cycle (a frame when
one is due at ``rate_hz``; None: every cycle). A frame is rendered only while
a camera client is connected; its capture time is the plant's time, s, so a
lockstep client can ask for exactly the frame of the step it just made.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from contextlib import AbstractContextManager
from typing import Any

from hil_bench.errors import ConfigError
from hil_bench.server import ServoSession

from .publisher import FrameStreamServer
from .stream import ENCODINGS

__all__ = ["PlantCamera"]


class PlantCamera:
    """Renders the open session's plant onto a :class:`FrameStreamServer`.

    Args:
        current: returns the open session (or None), called with the core's lock held.
        lock: the core's lock (the camera's accept thread takes it to send the first frame).
        host, port, allow_remote: where the camera stream listens.
        rate_hz: real-time frame rate, Hz (None: one frame per servo cycle).
        encoding: ``"raw"`` or ``"png"``.
    """

    def __init__(
        self,
        current: Callable[[], ServoSession | None],
        lock: AbstractContextManager[Any],
        *,
        host: str = "127.0.0.1",
        port: int = 0,
        allow_remote: bool = False,
        rate_hz: float | None = None,
        encoding: str = "raw",
    ) -> None:
        if encoding not in ENCODINGS:
            raise ConfigError(
                f"camera encoding {encoding!r}: must be one of {', '.join(ENCODINGS)}"
            )
        if rate_hz is not None and not (math.isfinite(rate_hz) and rate_hz > 0.0):
            raise ConfigError(f"camera rate {rate_hz!r} Hz: must be > 0")
        self._current = current
        self._lock = lock
        self.period_s = None if rate_hz is None else 1.0 / rate_hz
        self._next_due_s = -math.inf
        self.stream = FrameStreamServer(
            host=host,
            port=port,
            allow_remote=allow_remote,
            encoding=ENCODINGS[encoding],
            on_connect=self._first,
        )
        self.address = self.stream.address
        #: frames rendered, and the exceptions met rendering (never raised into the server)
        self.rendered = 0
        self.errors = 0

    def start(self) -> None:
        """Start listening for a camera client."""
        self.stream.start()

    def close(self) -> None:
        """Stop the stream."""
        self.stream.close()

    def session_ended(self) -> None:
        """The controller's session ended: drop its camera client."""
        self._next_due_s = -math.inf
        self.stream.drop_client()

    def report(self, session: ServoSession, *, periodic: bool = False) -> None:
        """A state report was made: send its frame (``periodic``: only if one is due)."""
        if not self.stream.connected:
            return
        t_s = session.plant.time_s
        if periodic and self.period_s is not None:
            if t_s < self._next_due_s - 1e-9:
                return
            due_s = self._next_due_s + self.period_s  # keeps the phase: the mean rate is rate_hz
            self._next_due_s = due_s if due_s > t_s else t_s + self.period_s
        self._send(session)

    def _send(self, session: ServoSession) -> None:
        try:
            frame = session.plant.render_frame()
            self.rendered += 1
            self.stream.publish(session.plant.time_s, frame)
        except Exception:  # a failed render must not take the server down
            self.errors += 1

    def _first(self) -> None:
        with self._lock:
            session = self._current()
            if session is not None:
                self._send(session)
