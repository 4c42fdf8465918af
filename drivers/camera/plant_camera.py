"""The plant server's virtual camera on the camera stream: snapshot, render, stamp, send.

The socket server calls :meth:`PlantCamera.report` with every state report it
makes (under the core's lock): the reply to STEP and to ``STATE?`` (lockstep
and on request: always a frame) and each real-time servo cycle (a frame when
one is due at ``rate_hz``; None: every cycle). A frame is made only while a
camera client is connected; its capture time is the plant's time, s, so a
lockstep client can ask for exactly the frame of the step it just made.

Nothing is drawn under the lock: :meth:`PlantCamera.report` takes a
:class:`~hil_bench.plant.plant.SceneSnapshot` (microseconds) and hands it to a
:class:`~hil_bench.plant.render_process.RenderProcess`, whose receiver thread
publishes the frame when it is drawn. So a VEL never waits for a picture
(issue 17): the renderer holds the GIL for the whole frame, which is why it is a
process and not a thread. A frame asked for by a request is always drawn; a
periodic one that the renderer has not started when the next is due is replaced
by it (the stream carries the newest state; :attr:`PlantCamera.replaced`).
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable
from contextlib import AbstractContextManager
from typing import Any

from hil_bench.errors import ConfigError
from hil_bench.plant.config import PlantConfig
from hil_bench.plant.render_process import RenderProcess
from hil_bench.server import ServoSession
from hil_bench.types import FrameU8

from .publisher import FrameStreamServer
from .stream import ENCODINGS

__all__ = ["PlantCamera"]


class PlantCamera:
    """Renders the open session's plant onto a :class:`FrameStreamServer`.

    Args:
        current: returns the open session (or None), called with the core's lock held.
        lock: the core's lock (the camera's accept thread takes it to send the first frame).
        plant_config: the plant's configuration (the render process draws its scene).
        host, port, allow_remote: where the camera stream listens.
        rate_hz: real-time frame rate, Hz (None: one frame per servo cycle).
        encoding: ``"raw"`` or ``"png"``.
        announce: prints a line for the user (a render process that ended).
    """

    def __init__(
        self,
        current: Callable[[], ServoSession | None],
        lock: AbstractContextManager[Any],
        plant_config: PlantConfig,
        *,
        host: str = "127.0.0.1",
        port: int = 0,
        allow_remote: bool = False,
        rate_hz: float | None = None,
        encoding: str = "raw",
        announce: Callable[[str], None] | None = None,
    ) -> None:
        if encoding not in ENCODINGS:
            raise ConfigError(
                f"camera encoding {encoding!r}: must be one of {', '.join(ENCODINGS)}"
            )
        if rate_hz is not None and not (math.isfinite(rate_hz) and rate_hz > 0.0):
            raise ConfigError(f"camera rate {rate_hz!r} Hz: must be > 0")
        if encoding == "png":  # loaded now, not by the first frame's encoding (70 ms)
            importlib.import_module("cv2")
        self._current = current
        self._lock = lock
        self._announce = announce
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
        try:
            self._renderer = RenderProcess(plant_config, self._publish, self._render_failed)
        except BaseException:
            self.stream.close()
            raise

    @property
    def rendered(self) -> int:
        """Frames drawn."""
        return self._renderer.rendered

    @property
    def replaced(self) -> int:
        """Periodic frames replaced by a newer one before they were drawn."""
        return self._renderer.replaced

    @property
    def errors(self) -> int:
        """Frames lost to a failure (rendering or sending; never raised into the server)."""
        return self._renderer.errors

    def start(self) -> None:
        """Start listening for a camera client."""
        self.stream.start()

    def close(self) -> None:
        """Stop the renderer and the stream."""
        self._renderer.close()
        self.stream.close()

    def session_ended(self) -> None:
        """The controller's session ended: drop its camera client."""
        self._next_due_s = -math.inf
        self.stream.drop_client()

    def report(self, session: ServoSession, *, periodic: bool = False) -> None:
        """A state report was made: send its frame (``periodic``: only if one is due at
        ``rate_hz``; a request: only if the plant's camera took a frame at this sample,
        as it does at every one unless the scenario's ``plant.camera_rate_hz`` is slower)."""
        if not self.stream.connected:
            return
        t_s = session.plant.time_s
        if not periodic and session.plant.newest_frame_s < t_s - 1e-9:
            return  # a camera slower than the steps took no frame at this one (its last was sent)
        if periodic and self.period_s is not None:
            if t_s < self._next_due_s - 1e-9:
                return
            due_s = self._next_due_s + self.period_s  # keeps the phase: the mean rate is rate_hz
            self._next_due_s = due_s if due_s > t_s else t_s + self.period_s
        self._renderer.submit(session.plant.snapshot(), keep=not periodic)

    def _render_failed(self, why: str) -> None:
        """The render process is gone: end the camera client's stream (it then reads a
        closed stream, not a frame that never comes), and say so."""
        self.stream.drop_client()
        if self._announce is not None:
            self._announce(f"hil-bench plant: camera: {why}")

    def _publish(self, capture_s: float, frame: FrameU8) -> None:
        """The render process's receiver thread: send a drawn frame (no lock held)."""
        self.stream.publish(capture_s, frame)

    def _first(self) -> None:
        with self._lock:
            session = self._current()
            if session is not None:
                self._renderer.submit(session.plant.snapshot(), keep=True)
