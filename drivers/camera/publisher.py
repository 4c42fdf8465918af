"""The plant server's end of the camera stream: a listener, one camera client at a time.

The server renders a frame only while a client is connected (:attr:`connected`)
and hands it to :meth:`FrameStreamServer.publish`, which numbers it (0, 1, 2,
... per client connection), encodes it (``HBCF`` v1, raw RGB or PNG) and sends
it. A second camera client is closed at once (counted in :attr:`refused`); a
client that stops reading for ``send_timeout_s`` or whose link fails is dropped.
``on_connect`` runs (in the accept thread) when a client is admitted: the
plant server sends it the current frame, so a lockstep client never waits for
a frame that was rendered before it connected.
"""

from __future__ import annotations

import select
import socket
import threading
from collections.abc import Callable

from drivers.tcp import close_tcp, listen_tcp, send_parts
from hil_bench.errors import ConfigError
from hil_bench.types import FrameU8

from ..socket.connection import is_loopback
from .stream import RAW, encode_frame_parts

__all__ = ["FrameStreamServer"]

_ACCEPT_POLL_S = 0.1  # how often the accept thread looks at the stop flag


class FrameStreamServer:
    """Listens for a camera client and sends it frames.

    Args:
        host, port: where to listen (``port=0`` picks a free one; see :attr:`address`).
        allow_remote: allow a non-loopback ``host``.
        encoding: :data:`~drivers.camera.stream.RAW` or ``PNG``.
        on_connect: called after a client is admitted (from the accept thread).
        send_timeout_s: a client that does not read for this long is dropped, s.
    """

    def __init__(
        self,
        *,
        host: str = "127.0.0.1",
        port: int = 0,
        allow_remote: bool = False,
        encoding: int = RAW,
        on_connect: Callable[[], None] | None = None,
        send_timeout_s: float = 2.0,
    ) -> None:
        if not is_loopback(host) and not allow_remote:
            raise ConfigError(
                f"refusing to serve the camera on {host!r}: not a loopback "
                "address (pass --allow-remote)"
            )
        self._listener = listen_tcp(host, port, 2, _ACCEPT_POLL_S, "camera")
        self.address: tuple[str, int] = self._listener.getsockname()[:2]
        self.encoding = encoding
        self.on_connect = on_connect
        self.send_timeout_s = send_timeout_s
        self._lock = threading.Lock()
        self._client: socket.socket | None = None
        self._seq = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.sent = 0  # frames sent
        self.refused = 0  # second clients closed
        self.dropped = 0  # clients dropped (link failed, not reading)

    @property
    def connected(self) -> bool:
        """True while a camera client is connected (render frames only then)."""
        return self._client is not None

    def start(self) -> None:
        """Start the accept thread."""
        self._thread = threading.Thread(target=self._accept_loop, name="camera-accept", daemon=True)
        self._thread.start()

    def _accept_loop(self) -> None:
        while not self._stop.is_set():
            try:
                sock, _ = self._listener.accept()
            except TimeoutError:
                continue
            except OSError:
                break
            self._admit(sock)

    def _admit(self, sock: socket.socket) -> None:
        with self._lock:
            if self._client is not None and _closed_by_peer(self._client):
                self._drop_locked()
            busy = self._client is not None
            if not busy:
                sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                sock.settimeout(self.send_timeout_s)
                self._client, self._seq = sock, 0
        if busy:
            self.refused += 1
            sock.close()
            return
        if self.on_connect is not None:
            self.on_connect()

    def publish(self, capture_s: float, frame: FrameU8) -> bool:
        """Send ``frame`` captured at ``capture_s`` (s) to the client; False if none took it."""
        with self._lock:
            client = self._client
            if client is None:
                return False
            header, payload = encode_frame_parts(self._seq, capture_s, frame, self.encoding)
            try:
                send_parts(client, [header, payload])  # (the pixels are not copied first)
            except OSError:
                self.dropped += 1
                self._drop_locked()
                return False
            self._seq += 1
            self.sent += 1
        return True

    def drop_client(self) -> None:
        """Drop the camera client (its controller's session ended)."""
        with self._lock:
            self._drop_locked()

    def _drop_locked(self) -> None:
        client, self._client = self._client, None
        if client is not None:
            close_tcp(client)

    def close(self) -> None:
        """Stop accepting, drop the client, close the listener (idempotent)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        with self._lock:
            self._drop_locked()
        self._listener.close()


def _closed_by_peer(sock: socket.socket) -> bool:
    """True if a camera client (which never sends) has closed its end (never blocks)."""
    try:
        readable, _, _ = select.select([sock], [], [], 0.0)
        return bool(readable) and sock.recv(1, socket.MSG_PEEK) == b""
    except OSError:
        return True
