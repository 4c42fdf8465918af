"""FrameStreamServer -> FrameStreamSource on loopback; a garbled stream is refused, not used;
a refused, ended or silent stream is a link error naming its address."""

from __future__ import annotations

import socket
import threading
from collections.abc import Iterator

import numpy as np
import pytest

from drivers.camera import CameraSource, FrameStreamSource
from drivers.camera.publisher import FrameStreamServer
from drivers.camera.stream import HEADER_BYTES, PNG, encode_frame
from hil_bench.errors import ConfigError, LinkError, LinkTimeoutError

TIMEOUT_S = 5.0


def _frame(value: int) -> np.ndarray:
    frame = np.zeros((6, 8, 3), np.uint8)
    frame[2:4, 3:5] = (value, 255 - value, 7)
    return frame


def _server(encoding: int = 0) -> tuple[FrameStreamServer, threading.Event]:
    admitted = threading.Event()
    srv = FrameStreamServer(encoding=encoding, on_connect=admitted.set)
    srv.start()
    return srv, admitted


@pytest.fixture
def server() -> Iterator[tuple[FrameStreamServer, threading.Event]]:
    srv, admitted = _server()
    yield srv, admitted
    srv.close()


def _connect(server: tuple[FrameStreamServer, threading.Event]) -> FrameStreamSource:
    """A source the server has admitted (``on_connect`` ran), its first frame read."""
    srv, admitted = server
    source = FrameStreamSource(*srv.address)
    assert admitted.wait(TIMEOUT_S)
    assert srv.publish(0.0, _frame(0))
    assert source.read(TIMEOUT_S) is not None
    return source


def test_frames_arrive_in_order_with_their_seq_and_capture_time(
    server: tuple[FrameStreamServer, threading.Event],
) -> None:
    source = _connect(server)
    srv = server[0]
    assert isinstance(source, CameraSource)
    for k in (1, 2, 3):
        assert srv.publish(0.02 * k, _frame(10 * k))
        got = source.read_at(0.02 * k, TIMEOUT_S)
        assert got is not None
        seq, capture_s, frame = got
        assert capture_s == 0.02 * k
        assert np.array_equal(frame, _frame(10 * k))
        assert seq >= k
    assert source.read(0.0) is None  # nothing new: the newest was handed out already
    assert source.errors == {}
    source.close()


def test_png_frames_decode_to_the_same_pixels() -> None:
    srv, admitted = _server(PNG)
    try:
        source = _connect((srv, admitted))
        assert srv.publish(1.5, _frame(99))
        got = source.read_at(1.5, TIMEOUT_S)
        assert got is not None
        assert np.array_equal(got[2], _frame(99))
        source.close()
    finally:
        srv.close()


def test_a_second_camera_client_is_closed_and_the_first_keeps_the_stream(
    server: tuple[FrameStreamServer, threading.Event],
) -> None:
    first = _connect(server)
    srv = server[0]
    second = FrameStreamSource(*srv.address)
    with pytest.raises(LinkError, match=f"camera stream 127.0.0.1:{srv.address[1]} ended"):
        second.read(TIMEOUT_S)  # closed by the server without a frame
    assert second.ended
    assert srv.refused == 1
    assert srv.publish(0.5, _frame(5))
    assert first.read_at(0.5, TIMEOUT_S) is not None
    first.close()
    second.close()


def test_a_camera_that_is_not_there_is_a_link_error_naming_its_address() -> None:
    with socket.create_server(("127.0.0.1", 0)) as probe:
        port = probe.getsockname()[1]
    with pytest.raises(LinkError, match=f"cannot connect to the camera stream 127.0.0.1:{port}"):
        FrameStreamSource("127.0.0.1", port, connect_timeout_s=1.0)


def test_a_silent_stream_is_a_link_timeout_and_a_closed_one_a_link_error() -> None:
    with socket.create_server(("127.0.0.1", 0)) as listener:
        source = FrameStreamSource(*listener.getsockname()[:2])
        peer, _ = listener.accept()
        with peer:  # accepted, never sends
            with pytest.raises(LinkTimeoutError, match=r"no frame captured at 0\.5 s"):
                source.read_at(0.5, 0.05)
            assert source.read(0.0) is None  # real time: no new frame yet is not an error
    source.close()
    with pytest.raises(LinkError, match="is closed"):
        source.read(0.0)


def test_the_camera_refuses_a_remote_address_unless_allowed() -> None:
    with pytest.raises(ConfigError, match="not a loopback"):
        FrameStreamServer(host="0.0.0.0")


def test_a_garbled_and_truncated_stream_is_counted_and_never_handed_out() -> None:
    good = encode_frame(1, 0.04, _frame(40))
    garbled = bytearray(encode_frame(0, 0.02, _frame(20)))
    garbled[0:4] = b"JUNK"  # a bad magic
    bad_size = bytearray(encode_frame(2, 0.06, _frame(60)))
    bad_size[21] ^= 0x01  # width no longer matches the raw payload size
    bad_png = bytearray(encode_frame(3, 0.08, _frame(80), PNG))
    bad_png[HEADER_BYTES + 1 : HEADER_BYTES + 9] = b"garbage!"  # the payload no longer decodes
    truncated = encode_frame(4, 0.10, _frame(90))[:-5]
    with socket.create_server(("127.0.0.1", 0)) as listener:
        source = FrameStreamSource(*listener.getsockname()[:2])
        peer, _ = listener.accept()
        with peer:
            for bad, t_s in ((garbled, 0.02), (bad_size, 0.06), (bad_png, 0.08)):
                peer.sendall(bytes(bad))
                assert source.read_at(t_s, TIMEOUT_S) is None  # refused: gives up at once
            peer.sendall(good)
            got = source.read_at(0.04, TIMEOUT_S)
            assert got is not None
            assert got[0] == 1
            assert np.array_equal(got[2], _frame(40))
            peer.sendall(truncated)
        with pytest.raises(LinkError, match="ended"):
            source.read(TIMEOUT_S)  # the stream ends inside a frame
        assert source.ended
    assert source.errors == {"header": 2, "payload": 1, "truncated": 1}
    assert "bytes held" in source.last_error
    assert source.frames == 1
    source.close()
