"""The socket server's small parts: its counters, one connection, address and error mapping."""

from __future__ import annotations

import contextlib
import dataclasses
import ipaddress
import socket
import threading
import time
from dataclasses import dataclass, field

from hil_bench.errors import (
    BusyError,
    ConfigError,
    HilBenchError,
    LifecycleError,
    LimitError,
    ProtocolError,
)

from . import protocol as p
from .dialect import FRAGMENT_PAUSE_S, VplusDialect
from .messages import Hello, Message, State

__all__ = ["Connection", "ServerStats", "code_of", "is_loopback"]


@dataclass
class ServerStats:
    """The server's counters (read them after the threads settle)."""

    connections: int = 0
    refused_busy: int = 0
    handshake_timeouts: int = 0
    idle_timeouts: int = 0
    evicted: int = 0
    auth_refused: int = 0
    dropped_links: int = 0
    errors: dict[str, int] = field(default_factory=dict)  # ERR replies (and losses) by code

    def count(self, code: str) -> None:
        """One more ERR reply (or loss) of ``code``."""
        self.errors[code] = self.errors.get(code, 0) + 1


class Connection:
    """One controller's TCP connection: its socket, its mode, a send lock, message seqs.

    Args:
        sock, name: the socket and ``host:port`` of the peer.
        opened_s: monotonic time it was accepted, s.
        dialect: write and read as a V+ robot does (:mod:`drivers.socket.dialect`).
        index: the connection's number on the server (seeds the dialect's cuts).
    """

    def __init__(
        self,
        sock: socket.socket,
        name: str,
        opened_s: float = 0.0,
        *,
        dialect: VplusDialect | None = None,
        index: int = 0,
    ) -> None:
        self.sock, self.name = sock, name
        self.lockstep = False
        self.period_s = 0.0
        #: monotonic time the connection was accepted, s
        self.opened_s = opened_s
        #: monotonic time of the last request answered without an ERR, s
        self.last_valid_s = opened_s
        #: whether this connection's HELLO opened the session (it holds the robot)
        self.holds = False
        #: whether it ever held the robot (its goodbye or its drop is announced)
        self.held = False
        #: set when the connection is to be closed after its reply (a refused HELLO)
        self.closing = False
        #: authentication: this connection's challenge and the HELLO it answers
        self.nonce: str | None = None
        self.pending_hello: Hello | None = None
        #: the V+ dialect this connection speaks, if any
        self.dialect = dialect
        self._fragments = None if dialect is None else dialect.fragmenter(index)
        #: longest request line read, newline included, bytes
        self.max_line_bytes = p.MAX_LINE_BYTES if dialect is None else dialect.max_request_bytes
        #: the count (not wrapped) of the last VEL/ALTER accepted; None before any
        self.command_count: int | None = None
        self._sent = 0 if dialect is None else dialect.seq_start  # the next message's seq
        self._lock = threading.Lock()

    def next_seq(self) -> int:
        """A placeholder seq for a message being built: :meth:`send` numbers it."""
        return 0

    def send(self, message: Message) -> bool:
        """Number ``message`` (0, 1, 2, ... modulo 2**24 on this connection, in the order
        sent, whichever thread sends it) and send it; on failure drop the link (the
        handler closes the session). A client that does not read is dropped once a send
        blocks for longer than the socket's timeout (its receive buffer is full)."""
        # encoded before the lock (a STATE takes a while), numbered under it; a message
        # that cannot be encoded raises here and takes no number
        bare = message if message.seq == 0 else dataclasses.replace(message, seq=0)
        line = p.encode(bare) if self.dialect is None else self.dialect.encode(bare)
        hold: int | None = None  # a push held back: its release is timed after the lock
        try:
            with self._lock:
                data = p.numbered(line, self._sent % p.SEQ_MODULUS)
                self._sent += 1
                if self._fragments is None:
                    self.sock.sendall(data)
                else:
                    push = isinstance(message, State) and message.re == -1
                    pieces = self._fragments.pieces(data, push=push)
                    if not pieces:  # held: sent with the next line, or alone after hold_s
                        hold = self._fragments.held
                    self._send_pieces(pieces)
        except OSError:
            self.kill()
            return False
        if hold is not None:
            self._release_later(hold)
        return True

    def _send_pieces(self, pieces: list[bytes]) -> None:
        """Send a line's pieces, pausing between them (the send lock held)."""
        for k, piece in enumerate(pieces):
            if k:
                time.sleep(FRAGMENT_PAUSE_S)  # the peer reads half a line
            self.sock.sendall(piece)

    def _release_later(self, hold: int) -> None:
        assert self.dialect is not None
        timer = threading.Timer(self.dialect.hold_s, self._release, args=(hold,))
        timer.daemon = True
        timer.start()

    def _release(self, hold: int) -> None:
        """Send push hold number ``hold`` alone if no line has taken it along."""
        assert self._fragments is not None
        try:
            with self._lock:
                self._send_pieces(self._fragments.release(hold))
        except OSError:
            self.kill()

    def kill(self) -> None:
        """Shut the socket down; the connection thread then sees EOF and closes the session."""
        with contextlib.suppress(OSError):
            self.sock.shutdown(socket.SHUT_RDWR)


def is_loopback(host: str) -> bool:
    """True for localhost and loopback IP literals (a host name other than localhost is not)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def code_of(exc: HilBenchError) -> str:
    """The ERR code for an error raised by the core or the session."""
    if isinstance(exc, BusyError):
        return p.BUSY
    if isinstance(exc, LimitError):
        return p.NONFINITE if "finite" in str(exc) else p.RANGE
    if isinstance(exc, LifecycleError):
        return p.NOT_ENABLED if "not enabled" in str(exc) else p.LIFECYCLE
    if isinstance(exc, ProtocolError):
        return p.STALE if "seq must increase" in str(exc) else p.MALFORMED
    if isinstance(exc, ConfigError):
        return p.RANGE
    return p.INTERNAL
