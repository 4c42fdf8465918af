"""The controller's TCP link: which error each way a link fails is, and that it names the server.

The peers here are bare loopback sockets driven from the test's own thread: a
listener whose backlog completes the connect, accepted and then closed, silent,
or sending garbage. The only waits are the link's own timeouts (0.05 s).
"""

from __future__ import annotations

import socket
from collections.abc import Iterator

import pytest

from drivers.socket.link import ClientLink
from drivers.socket.messages import Enable
from drivers.tcp import connect_tcp
from hil_bench.errors import HilBenchError, LinkError, LinkTimeoutError, ProtocolError

SHORT_S = 0.05  # the link's timeout: the test waits this long, never longer


@pytest.fixture
def listener() -> Iterator[socket.socket]:
    with socket.create_server(("127.0.0.1", 0)) as sock:
        yield sock


def _closed_port() -> int:
    """A loopback port nothing listens on (bound, then closed)."""
    with socket.create_server(("127.0.0.1", 0)) as probe:
        port: int = probe.getsockname()[1]
    return port


def test_a_refused_connect_is_a_link_error_naming_host_and_port() -> None:
    port = _closed_port()
    with pytest.raises(LinkError, match=f"cannot connect to the plant server 127.0.0.1:{port}"):
        connect_tcp("127.0.0.1", port, 1.0, "plant server")
    with pytest.raises(ConnectionError):  # a caller that only knows the builtins
        ClientLink("127.0.0.1", port, connect_timeout_s=1.0)


def test_a_server_that_closes_is_a_link_error(listener: socket.socket) -> None:
    host, port = listener.getsockname()[:2]
    link = ClientLink(host, port)
    peer, _ = listener.accept()
    peer.close()
    link.send(Enable(1, 0.0))
    with pytest.raises(LinkError, match=f"plant server {host}:{port} is down: .*closed") as err:
        link.reply(1.0)
    assert not isinstance(err.value, TimeoutError)
    with pytest.raises(LinkError):  # the failure is kept: every later wait raises it
        link.next_push(0, 1.0)
    link.close()


def test_a_silent_server_is_a_link_timeout(listener: socket.socket) -> None:
    host, port = listener.getsockname()[:2]
    link = ClientLink(host, port)
    peer, _ = listener.accept()
    with peer:
        link.send(Enable(1, 0.0))
        with pytest.raises(LinkTimeoutError, match=f"no reply from the plant server {host}:{port}"):
            link.reply(SHORT_S)
        with pytest.raises(TimeoutError, match="sent no state for 50 ms"):
            link.next_push(0, SHORT_S)
    link.close()


def test_a_garbled_line_stays_a_protocol_error(listener: socket.socket) -> None:
    host, port = listener.getsockname()[:2]
    link = ClientLink(host, port)
    peer, _ = listener.accept()
    with peer:
        peer.sendall(b"NOT A MESSAGE\n")
        with pytest.raises(ProtocolError, match=f"{host}:{port} sent a bad line") as err:
            link.reply(1.0)
        assert not isinstance(err.value, LinkError)
    link.close()


def test_a_closed_link_raises_at_once(listener: socket.socket) -> None:
    host, port = listener.getsockname()[:2]
    link = ClientLink(host, port)
    link.close()
    with pytest.raises(LinkError, match="is closed"):
        link.reply(5.0)  # not waited out: the link knows it is closed
    assert isinstance(LinkError("x"), HilBenchError)
