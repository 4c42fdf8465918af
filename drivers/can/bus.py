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
standard python-can log (``.blf`` or ``.asc``, through
:class:`~drivers.can.recording.BusRecorder`, which a killed process loses at most
0.5 s of; readable by ``python -m can.player``, ``python -m can.viewer`` and
``can.LogReader``) and,
for the controller side, runs a receiver thread that stamps each frame's
arrival on the monotonic clock.

Errors (as python-can's CanInterfaceNotImplementedError / CanInitializationError):
an interface that does not exist or whose package is missing, or a bad
argument, is a :class:`ConfigError`; a bus that exists in configuration but
cannot be opened (no such device, a remote server that refuses) or a send that
fails is a :class:`LinkError` naming ``interface/channel``.
"""

from __future__ import annotations

import queue
import socket
import threading
import time
from pathlib import Path
from typing import Any

import can

from drivers.can.recording import LOG_SUFFIXES, BusRecorder
from hil_bench.errors import ConfigError, LinkError

__all__ = ["LOG_SUFFIXES", "CanLink", "open_bus"]


def open_bus(interface: str, channel: str, bitrate: int | None = None) -> can.BusABC:
    """A python-can bus on ``interface``/``channel`` (``bitrate`` in bit/s where it applies).

    Raises:
        ConfigError: the interface is unknown or its package is missing, or an argument
            is refused.
        LinkError: the bus cannot be opened (no such device, connection refused).
    """
    kwargs: dict[str, Any] = {}
    if bitrate is not None and interface not in ("socketcan", "virtual"):
        kwargs["bitrate"] = int(bitrate)
    try:
        bus = can.Bus(interface=interface, channel=channel, **kwargs)
    except (can.CanInterfaceNotImplementedError, ValueError, ImportError, AssertionError) as exc:
        raise ConfigError(f"CAN bus {interface}/{channel}: cannot open: {exc}") from exc
    except (can.CanError, OSError) as exc:  # CanInitializationError, refused, no device
        raise LinkError(f"CAN bus {interface}/{channel}: cannot open: {exc}") from exc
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
        name: the bus in messages, ``interface/channel`` (default: python-can's
            ``channel_info``).
    """

    def __init__(
        self, bus: can.BusABC, log_path: str | Path | None = None, *, name: str | None = None
    ) -> None:
        self.bus = bus
        self.name = name or bus.channel_info
        self._lock = threading.Lock()
        self._recorder: BusRecorder | None = None
        if log_path is not None:
            try:
                self._recorder = BusRecorder(log_path)
            except BaseException:  # the link owns the bus: release it
                bus.shutdown()
                raise
        self._rx: queue.SimpleQueue[tuple[float, can.Message]] = queue.SimpleQueue()
        self._running = False
        self._thread: threading.Thread | None = None
        #: exception that ended the receiver thread, if one did
        self.rx_error: BaseException | None = None

    def _record(self, msg: can.Message) -> None:
        if self._recorder is not None:
            self._recorder.record(msg)

    def send(self, msg: can.Message) -> None:
        """Send one frame (and record it, stamped now on the wall clock).

        Raises:
            LinkError: the bus refused the frame (it is down, its buffer is full).
        """
        msg.timestamp = time.time()
        msg.is_rx = False
        try:
            with self._lock:
                self.bus.send(msg)
        except Exception as exc:  # interfaces raise their own kinds (a remote's WebsocketClosed)
            raise LinkError(f"CAN bus {self.name}: send failed: {exc}") from exc
        self._record(msg)

    def recv(self, timeout_s: float) -> can.Message | None:
        """The next frame within ``timeout_s`` seconds, or None (recorded on arrival).

        Raises:
            LinkError: the bus went away (its interface failed, a remote server died).
        """
        try:
            msg = self.bus.recv(timeout_s)
        except Exception as exc:  # interfaces raise their own kinds (a remote's WebsocketClosed)
            raise LinkError(f"the CAN bus {self.name} went away: {exc}") from None
        if msg is not None:
            self._record(msg)
        elif self._recorder is not None:
            self._recorder.flush_if_due()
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
        except Exception:  # the bus is gone already (a remote server died)
            # python-can's own marker: its finaliser would try the shutdown again
            self.bus._is_shutdown = True
        finally:
            if self._recorder is not None:
                self._recorder.close()
