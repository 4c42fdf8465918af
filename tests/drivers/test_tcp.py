"""``send_parts``: whole parts, in order, through partial sends; one deadline for all."""

from __future__ import annotations

import socket
import threading

import numpy as np
import pytest

from drivers.tcp import send_parts


def _small_pair() -> tuple[socket.socket, socket.socket]:
    a, b = socket.socketpair()
    a.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 4096)  # many partial sends
    b.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    return a, b


def test_parts_arrive_whole_and_in_order_through_partial_sends() -> None:
    sender, receiver = _small_pair()
    pixels = np.arange(300_000, dtype=np.uint32).view(np.uint8)  # 1.2 MB
    header = b"HEAD" * 7
    got = bytearray()

    def read() -> None:
        while len(got) < len(header) + pixels.size:
            got.extend(receiver.recv(65536))

    reader = threading.Thread(target=read)
    reader.start()
    with sender, receiver:
        sender.settimeout(10.0)
        send_parts(sender, [header, b"", pixels.data])
        reader.join(10.0)
        assert sender.gettimeout() == 10.0  # put back
    assert bytes(got) == header + pixels.tobytes()


def test_a_peer_that_reads_nothing_ends_the_send_at_the_sockets_timeout() -> None:
    sender, receiver = _small_pair()
    with sender, receiver:
        sender.settimeout(0.2)
        with pytest.raises(TimeoutError):
            send_parts(sender, [b"x" * 1_000_000])
        assert sender.gettimeout() == 0.2
