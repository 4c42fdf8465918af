"""A TCP connection as the drivers open them: with a timeout, TCP_NODELAY, a clear error."""

from __future__ import annotations

import socket

from hil_bench.errors import ProtocolError


def connect_tcp(host: str, port: int, timeout_s: float, what: str) -> socket.socket:
    """A TCP connection with TCP_NODELAY; :class:`ProtocolError` naming ``what`` if it fails."""
    try:
        sock = socket.create_connection((host, port), timeout=timeout_s)
    except OSError as exc:
        raise ProtocolError(f"cannot connect to the {what} {host}:{port}: {exc}") from exc
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return sock
