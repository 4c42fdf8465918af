"""The controller's end of a ``hilbench/1`` TCP link: send lines, receive in a thread.

A reader thread decodes every line the server sends, stamps its arrival on the
monotonic clock and sorts it: pushed STATE reports (``re == -1``) replace the
newest one (a real-time client wants the freshest state, not a queue); every
other message is a reply and is queued in order (one reply per request, the
server answers in order). Each STATE also settles the command-to-application
latency of every command it shows applied: ``arrival - send time`` of that
command's ``seq``.

Any failure of the link (closed, reset, undecodable line) is kept and raised
to the waiting caller as :class:`ProtocolError` / :class:`DeadlineError`.
"""

from __future__ import annotations

import contextlib
import queue
import socket
import threading
import time
from collections import OrderedDict, deque
from collections.abc import Callable
from dataclasses import dataclass

from hil_bench.errors import DeadlineError, ProtocolError

from .messages import Message, Request, State
from .protocol import LineSplitter, MessageError, decode, encode

__all__ = ["ClientLink", "Received"]

_MAX_PENDING = 4096  # command send times kept for latency matching
_MAX_LATENCIES = 100_000  # latencies kept (about half an hour at 50 Hz)


@dataclass(frozen=True, slots=True)
class Received:
    """A message and its arrival time on the monotonic clock, s."""

    message: Message
    arrival_s: float


class ClientLink:
    """A TCP connection to a plant server.

    Args:
        host, port: the server.
        connect_timeout_s: how long to try to connect, s.
        clock: monotonic seconds (send and arrival stamps).
    """

    def __init__(self, host: str, port: int, *, connect_timeout_s: float = 2.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.clock = clock
        try:
            self._sock = socket.create_connection((host, port), timeout=connect_timeout_s)
        except OSError as exc:
            raise ProtocolError(f"cannot connect to the plant server {host}:{port}: {exc}") from exc
        self._sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._sock.settimeout(None)
        self._send_lock = threading.Lock()
        self._replies: queue.Queue[Received] = queue.Queue()
        self._cond = threading.Condition()
        self._latest: Received | None = None
        self._pushes = 0
        self._error: BaseException | None = None
        self._sent_s: OrderedDict[int, float] = OrderedDict()
        #: (seq, latency_s) of every command seen applied, in order
        self.latencies: deque[tuple[int, float]] = deque(maxlen=_MAX_LATENCIES)
        self._reader = threading.Thread(target=self._read_loop, name="socket-link", daemon=True)
        self._reader.start()

    # -- sending -----------------------------------------------------------------------
    def send(self, message: Request, *, command: bool = False) -> float:
        """Send one request; returns its send time, s. ``command``: track its latency.

        A failed send is not raised here: the server may have answered (``ERR busy``)
        before closing, and :meth:`reply` returns that answer first.
        """
        data = encode(message)
        with self._send_lock:
            t = self.clock()
            if command:
                with self._cond:
                    self._sent_s[message.seq] = t
                    while len(self._sent_s) > _MAX_PENDING:
                        self._sent_s.popitem(last=False)
            try:
                self._sock.sendall(data)
            except OSError as exc:  # raised by reply(), after any reply already received
                with self._cond:
                    self._error = self._error or exc
                    self._cond.notify_all()
        return t

    # -- receiving ---------------------------------------------------------------------
    def reply(self, timeout_s: float) -> Received:
        """The next reply (not a pushed STATE), waiting up to ``timeout_s``."""
        deadline = self.clock() + timeout_s
        while True:
            try:
                return self._replies.get(timeout=min(0.05, max(0.0, deadline - self.clock())))
            except queue.Empty:
                self._raise_if_failed()
                if self.clock() >= deadline:
                    raise DeadlineError(
                        f"no reply from the plant server in {timeout_s} s") from None

    def next_push(self, after: int, timeout_s: float) -> tuple[int, Received]:
        """The newest pushed STATE whose count is above ``after``; waits up to ``timeout_s``."""
        deadline = self.clock() + timeout_s
        with self._cond:
            while self._pushes <= after or self._latest is None:
                if self._error is not None:
                    raise ProtocolError(f"the link to the plant server failed: {self._error}")
                left_s = deadline - self.clock()
                if left_s <= 0.0:
                    raise DeadlineError(
                        f"the plant server sent no state for {timeout_s * 1e3:.0f} ms")
                self._cond.wait(left_s)
            return self._pushes, self._latest

    def latency_of(self, seq: int) -> float | None:
        """The measured command-to-application latency of command ``seq``, s, if seen."""
        with self._cond:
            for s, latency_s in reversed(self.latencies):
                if s == seq:
                    return latency_s
        return None

    @property
    def last_latency_s(self) -> float | None:
        """The latency of the newest command seen applied, s; None before any."""
        with self._cond:
            return self.latencies[-1][1] if self.latencies else None

    def close(self) -> None:
        """Close the socket and stop the reader (idempotent)."""
        with contextlib.suppress(OSError):
            self._sock.shutdown(socket.SHUT_RDWR)
        self._sock.close()
        self._reader.join(timeout=2.0)

    # -- the reader thread -------------------------------------------------------------
    def _raise_if_failed(self) -> None:
        if self._error is not None:
            raise ProtocolError(f"the link to the plant server failed: {self._error}")

    def _read_loop(self) -> None:
        splitter = LineSplitter()
        try:
            while True:
                data = self._sock.recv(65536)
                if not data:
                    raise ConnectionError("the plant server closed the connection")
                arrival_s = self.clock()
                for line in splitter.feed(data):
                    if isinstance(line, MessageError):
                        raise line
                    self._dispatch(Received(decode(line), arrival_s))
        except (OSError, ProtocolError) as exc:
            with self._cond:
                self._error = exc
                self._cond.notify_all()

    def _dispatch(self, received: Received) -> None:
        message = received.message
        if isinstance(message, State):
            self._settle(message.applied_seq, received.arrival_s)
            if message.re == -1:
                with self._cond:
                    self._latest = received
                    self._pushes += 1
                    self._cond.notify_all()
                return
        self._replies.put(received)

    def _settle(self, applied_seq: int, arrival_s: float) -> None:
        with self._cond:
            while self._sent_s:
                seq, sent_s = next(iter(self._sent_s.items()))
                if seq > applied_seq:
                    break
                del self._sent_s[seq]
                if seq == applied_seq:
                    self.latencies.append((seq, arrival_s - sent_s))
