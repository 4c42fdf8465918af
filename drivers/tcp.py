"""TCP as the drivers and plant servers open it: timeouts, TCP_NODELAY, clear errors."""

from __future__ import annotations

import contextlib
import socket
import time

from hil_bench.errors import ConfigError, LinkError


def connect_tcp(host: str, port: int, timeout_s: float, what: str) -> socket.socket:
    """A TCP connection with TCP_NODELAY, trying for up to ``timeout_s`` seconds.

    Raises:
        LinkError: naming ``what`` and ``host:port``, if the connection is refused, the
            host is unreachable or unknown, or no connection is made within ``timeout_s``
            (a link that cannot be opened, not one that went silent).
    """
    try:
        sock = socket.create_connection((host, port), timeout=timeout_s)
    except OSError as exc:
        raise LinkError(f"cannot connect to the {what} {host}:{port}: {exc}") from exc
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return sock


def listen_tcp(host: str, port: int, backlog: int, poll_s: float, what: str) -> socket.socket:
    """A listening socket whose ``accept`` times out every ``poll_s`` (to look at a stop
    flag); :class:`ConfigError` naming ``what`` if the address cannot be bound."""
    if not 0 <= port <= 65535:
        raise ConfigError(f"port {port} for the {what}: must be 1..65535 (0 picks a free one)")
    try:
        listener = socket.create_server((host, port), backlog=backlog)
    except (OSError, OverflowError) as exc:
        raise ConfigError(f"cannot listen for the {what} on {host}:{port}: {exc}") from exc
    listener.settimeout(poll_s)
    return listener


def close_tcp(sock: socket.socket) -> None:
    """Shut ``sock`` down both ways (a peer blocked on it sees EOF; an error because it is
    already gone is ignored), then close it."""
    with contextlib.suppress(OSError):
        sock.shutdown(socket.SHUT_RDWR)
    sock.close()


def send_parts(sock: socket.socket, parts: list[bytes | memoryview]) -> None:
    """Send ``parts`` one after another, whole, without joining them (``sendmsg``: a
    frame's header and its pixels go from where they are, with the GIL released while
    the kernel copies them). As ``sendall``, the socket's timeout bounds the whole send,
    not each call: ``TimeoutError`` once it has passed (other failures: OSError)."""
    views = [view for view in (memoryview(part).cast("B") for part in parts) if len(view)]
    timeout_s = sock.gettimeout()
    deadline_s = None if timeout_s is None else time.monotonic() + timeout_s
    try:
        while views:
            if deadline_s is not None:
                left_s = deadline_s - time.monotonic()
                if left_s <= 0.0:
                    raise TimeoutError(f"send not done within {timeout_s} s")
                sock.settimeout(left_s)
            sent = sock.sendmsg(views)
            while sent and views:
                if sent >= len(views[0]):
                    sent -= len(views.pop(0))
                else:
                    views[0], sent = views[0][sent:], 0
    finally:
        if deadline_s is not None:
            sock.settimeout(timeout_s)
