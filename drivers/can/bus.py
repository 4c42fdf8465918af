"""Building the python-can bus from configuration, and recording its traffic.

:func:`open_bus` makes a ``can.Bus`` from an interface, a channel and a bitrate:

* ``virtual`` -- python-can's in-process bus; every bus opened on the same
  channel name in one process hears the others (tests);
* ``remote`` -- python-can-remote's client: ``channel`` is the URL of a
  ``can_remote`` server, ``ws://127.0.0.1:54701``; TCP_NODELAY is switched on
  (python-can-remote's client leaves Nagle's algorithm on, which can hold small
  frames back for tens of ms);
* ``socketcan`` -- a Linux SocketCAN interface, ``can0`` or ``vcan0``; its
  bitrate is set with ``ip link`` (see ``docs/can.md``), not here;
* any other python-can interface (``pcan``, ``kvaser``, ``vector``...) with
  ``bitrate`` passed through.

:class:`CanLink` wraps a bus: it records every frame sent and received to a
standard python-can log (``.blf`` or ``.asc``, through ``can.Logger``; readable
by ``python -m can.player``, ``python -m can.viewer`` and ``can.LogReader``) and,
for the controller side, runs a receiver thread that stamps each frame's
arrival on the monotonic clock.
"""

from __future__ import annotations

import queue
import socket
import threading
import time
from pathlib import Path
from typing import Any

import can

from hil_bench.errors import ConfigError

__all__ = ["LOG_SUFFIXES", "CanLink", "open_bus"]

LOG_SUFFIXES = (".blf", ".asc")
"""Log formats written by :class:`CanLink` (by file suffix)."""


def open_bus(interface: str, channel: str, bitrate: int | None = None) -> can.BusABC:
    """A python-can bus; :class:`ConfigError` naming the interface if it cannot be opened."""
    kwargs: dict[str, Any] = {}
    if bitrate is not None and interface not in ("socketcan", "virtual"):
        kwargs["bitrate"] = int(bitrate)
    try:
        bus = can.Bus(interface=interface, channel=channel, **kwargs)
    except (can.CanError, OSError, ValueError, ImportError, AssertionError) as exc:
        raise ConfigError(f"CAN bus {interface}/{channel}: cannot open: {exc}") from exc
    if interface == "remote":
        sock = getattr(bus, "socket", None)
        if isinstance(sock, socket.socket):
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return bus


class CanLink:
    """A bus plus its recorder; thread-safe ``send``.

    Args:
        bus: the python-can bus (closed with the link).
        log_path: record all traffic here (``.blf`` or ``.asc``); None records nothing.
    """

    def __init__(self, bus: can.BusABC, log_path: str | Path | None = None) -> None:
        self.bus = bus
        self._lock = threading.Lock()
        self._writer: can.Listener | None = None
        if log_path is not None:
            path = Path(log_path)
            if path.suffix.lower() not in LOG_SUFFIXES:
                raise ConfigError(f"CAN log {path}: use a .blf or .asc file")
            path.parent.mkdir(parents=True, exist_ok=True)
            self._writer = can.Logger(str(path))
        self.log_path = None if log_path is None else Path(log_path)
        self._rx: queue.SimpleQueue[tuple[float, can.Message]] = queue.SimpleQueue()
        self._running = False
        self._thread: threading.Thread | None = None
        #: exception that ended the receiver thread, if one did
        self.rx_error: BaseException | None = None

    def _record(self, msg: can.Message) -> None:
        if self._writer is not None:
            with self._lock:
                if self._writer is not None:
                    self._writer.on_message_received(msg)

    def send(self, msg: can.Message) -> None:
        """Send one frame (and record it, stamped now on the wall clock)."""
        msg.timestamp = time.time()
        msg.is_rx = False
        with self._lock:
            self.bus.send(msg)
        self._record(msg)

    def recv(self, timeout_s: float) -> can.Message | None:
        """The next frame within ``timeout_s`` seconds, or None (recorded on arrival)."""
        msg = self.bus.recv(timeout_s)
        if msg is not None:
            self._record(msg)
        return msg

    # -- controller side: a receiver thread ------------------------------------------------
    def start_receiver(self, poll_s: float = 0.05) -> None:
        """Receive in a background thread; frames wait in :meth:`get` with their arrival time."""
        self._running = True
        self._thread = threading.Thread(
            target=self._receive, args=(poll_s,), name="can-rx", daemon=True
        )
        self._thread.start()

    def _receive(self, poll_s: float) -> None:
        try:
            while self._running:
                msg = self.recv(poll_s)
                if msg is not None:
                    self._rx.put((time.perf_counter(), msg))
        except Exception as exc:  # kept for the owner to report; the thread must not die silently
            self.rx_error = exc

    def get(self, timeout_s: float | None) -> tuple[float, can.Message] | None:
        """The next received ``(arrival perf_counter s, frame)``; None after ``timeout_s``.

        ``timeout_s`` 0 does not block; None blocks until a frame arrives.
        """
        try:
            if timeout_s is not None and timeout_s <= 0.0:
                return self._rx.get_nowait()
            return self._rx.get(timeout=timeout_s)
        except queue.Empty:
            return None

    def close(self) -> None:
        """Stop the receiver, shut the bus down and close the log (idempotent)."""
        self._running = False
        if self._thread is not None:
            self._thread.join(2.0)
            self._thread = None
        try:
            self.bus.shutdown()
        finally:
            with self._lock:
                writer, self._writer = self._writer, None
            if writer is not None:
                writer.stop()
