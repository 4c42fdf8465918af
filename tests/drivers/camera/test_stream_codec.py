"""The HBCF camera-frame codec: round trips, and nothing but ProtocolError for bad bytes."""

from __future__ import annotations

import contextlib
import math
import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.camera.stream import (
    HEADER,
    HEADER_BYTES,
    MAGIC,
    PNG,
    RAW,
    Frame,
    FrameHeader,
    FrameSplitter,
    decode_header,
    decode_payload,
    encode_frame,
    encode_header,
)
from hil_bench.errors import ProtocolError

frames = st.builds(
    lambda h, w, seed: np.random.default_rng(seed).integers(0, 256, (h, w, 3), dtype=np.uint8),
    st.integers(1, 12),
    st.integers(1, 12),
    st.integers(0, 2**32 - 1),
)
seqs = st.integers(0, 2**32 - 1)
times = st.floats(allow_nan=False, allow_infinity=False)


def _split(data: bytes) -> tuple[FrameHeader, bytes]:
    return decode_header(data), data[HEADER_BYTES:]


@given(frames, seqs, times, st.sampled_from([RAW, PNG]))
def test_every_frame_round_trips_exactly(
    frame: np.ndarray, seq: int, t: float, encoding: int
) -> None:
    header, payload = _split(encode_frame(seq, t, frame, encoding))
    assert (header.seq, header.capture_s, header.encoding) == (seq, t, encoding)
    assert (header.height_px, header.width_px) == frame.shape[:2]
    assert np.array_equal(decode_payload(header, payload), frame)


def test_the_header_is_28_bytes_big_endian() -> None:
    data = encode_header(FrameHeader(7, 0.5, 4, 2, RAW, 24))
    assert len(data) == HEADER_BYTES == 28
    assert data[:4] == MAGIC
    assert data[4] == 1
    assert data[5] == RAW
    assert struct.unpack(">I", data[8:12]) == (7,)
    assert struct.unpack(">d", data[12:20]) == (0.5,)
    assert struct.unpack(">HHI", data[20:28]) == (4, 2, 24)


def _header(**fields: object) -> bytes:
    values = {
        "magic": MAGIC,
        "version": 1,
        "encoding": RAW,
        "reserved": 0,
        "seq": 0,
        "capture_s": 0.0,
        "width": 4,
        "height": 2,
        "size": 24,
        **fields,
    }
    return HEADER.pack(*values.values())


@pytest.mark.parametrize(
    ("fields", "says"),
    [
        ({"magic": b"HBCX"}, "bad magic"),
        ({"version": 2}, "version 2"),
        ({"reserved": 1}, "reserved"),
        ({"encoding": 9}, "unknown encoding 9"),
        ({"width": 0, "size": 0}, "impossible width 0"),
        ({"height": 9000}, "impossible height 9000"),
        ({"size": 23}, "raw payload of 23 bytes"),
        ({"encoding": PNG, "size": 0}, "PNG payload of 0 bytes"),
        ({"capture_s": math.nan}, "not finite"),
    ],
)
def test_a_bad_header_is_refused_saying_what_and_where(
    fields: dict[str, object], says: str
) -> None:
    with pytest.raises(ProtocolError, match=says) as info:
        decode_header(_header(**fields), offset=1234)
    assert "offset 1234" in str(info.value)


def test_a_truncated_header_or_payload_is_refused() -> None:
    data = encode_frame(3, 1.0, np.zeros((2, 4, 3), np.uint8))
    with pytest.raises(ProtocolError, match="truncated header \\(27 of 28 bytes\\)"):
        decode_header(data[:27])
    header = decode_header(data)
    with pytest.raises(ProtocolError, match="seq 3: truncated payload \\(23 of 24 bytes\\)"):
        decode_payload(header, data[HEADER_BYTES:-1])


# found by fuzz/fuzz_camera_header.py: an 88-byte PNG with a mangled IDAT chunk
# type made OpenCV's decoder allocate 2.5 GB before refusing it
_FUZZ_OOM_FRAME = bytes.fromhex(
    "4842434601010000000000023ff0000000000000000600040000005889504e470d0a1a0a0000000d"
    "49484452000000060000000408020000002266d9140000001f4944412d081d65c1b10d00000cc2b0"
    "e4ffa3a960ad2d8f4c2829995052f21c51fe0205fa9ec5169900000049454e44ae426082"
)


def test_a_png_chunk_with_a_bad_crc_is_refused_before_decoding() -> None:
    header = decode_header(_FUZZ_OOM_FRAME)
    with pytest.raises(ProtocolError, match=r"PNG chunk b'IDA-' at byte 33: bad CRC"):
        decode_payload(header, _FUZZ_OOM_FRAME[HEADER_BYTES:])


def test_a_png_whose_own_size_differs_from_the_header_is_refused() -> None:
    data = encode_frame(1, 0.0, np.zeros((4, 6, 3), np.uint8), PNG)
    header = decode_header(data)
    taller = FrameHeader(1, 0.0, 6, 5, PNG, header.payload_bytes)
    with pytest.raises(ProtocolError, match="PNG of 6x4 px, header says 6x5"):
        decode_payload(taller, data[HEADER_BYTES:])


def test_a_png_chunk_claiming_more_bytes_than_remain_is_refused() -> None:
    data = bytearray(encode_frame(1, 0.0, np.zeros((4, 6, 3), np.uint8), PNG)[HEADER_BYTES:])
    data[33:37] = (1 << 30).to_bytes(4, "big")  # the second chunk's length
    header = FrameHeader(1, 0.0, 6, 4, PNG, len(data))
    with pytest.raises(ProtocolError, match="claims 1073741824 bytes"):
        decode_payload(header, bytes(data))


def test_a_png_payload_that_is_not_a_png_is_refused() -> None:
    header = FrameHeader(0, 0.0, 4, 2, PNG, 10)
    with pytest.raises(ProtocolError, match="not a PNG"):
        decode_payload(header, b"\x89PNG-junk!")


@settings(max_examples=300)
@given(st.binary(max_size=200), st.integers(0, 10**6))
def test_arbitrary_bytes_raise_only_protocol_error(data: bytes, offset: int) -> None:
    try:
        header = decode_header(data, offset=offset)
    except ProtocolError:
        return
    with contextlib.suppress(ProtocolError):
        decode_payload(header, data[HEADER_BYTES:])


@settings(max_examples=200)
@given(frames, st.binary(max_size=64), st.integers(0, 10**4), st.integers(1, 50))
def test_the_splitter_refuses_garbage_and_resynchronises_on_the_next_frame(
    frame: np.ndarray, garbage: bytes, flip: int, chunk: int
) -> None:
    good = encode_frame(1, 0.25, frame)
    corrupt = bytearray(encode_frame(0, 0.0, frame))
    corrupt[flip % HEADER_BYTES] ^= 0xFF  # one header byte garbled
    stream = garbage + bytes(corrupt) + good
    splitter = FrameSplitter()
    out: list[Frame | ProtocolError] = []
    for i in range(0, len(stream), chunk):
        out += splitter.feed(stream[i : i + chunk])
    decoded = [item for item in out if isinstance(item, Frame)]
    assert all(isinstance(item, Frame | ProtocolError) for item in out)
    # the good frame always comes through intact; a garbled one never does unless the
    # flipped byte left its header valid (a flipped seq, time or reserved-free field)
    assert decoded
    assert np.array_equal(decoded[-1].pixels, frame)
    assert decoded[-1].header.seq == 1
    assert decoded[-1].header.capture_s == 0.25
    assert splitter.pending_bytes < HEADER_BYTES + frame.size


@settings(max_examples=100)
@given(frames, st.binary(max_size=40), st.lists(st.integers(1, 5000), min_size=1, max_size=20))
def test_bytes_written_into_the_read_buffer_split_as_fed_bytes_do(
    frame: np.ndarray, garbage: bytes, reads: list[int]
) -> None:
    """A socket's ``recv_into`` may write fewer bytes than the buffer holds: whatever the
    sizes, the frames and errors are those of :meth:`FrameSplitter.feed`."""
    stream = garbage + encode_frame(0, 0.5, frame) + encode_frame(1, 0.75, frame, PNG)
    fed = FrameSplitter().feed(stream)
    splitter = FrameSplitter()
    out: list[Frame | ProtocolError] = []
    at, k = 0, 0
    while at < len(stream):
        target = splitter.read_buffer()
        count = min(len(target), reads[k % len(reads)], len(stream) - at)
        target[:count] = stream[at : at + count]
        at, k = at + count, k + 1
        out += splitter.commit(count)
    assert [type(item) for item in out] == [type(item) for item in fed]
    got = [item for item in out if isinstance(item, Frame)]
    assert [f.header.seq for f in got] == [0, 1]
    for f in got:
        assert np.array_equal(f.pixels, frame)
    assert splitter.pending_bytes == 0


def test_the_splitter_says_what_it_holds_mid_header_and_mid_payload() -> None:
    frame = np.full((2, 3, 3), 7, np.uint8)
    data = encode_frame(5, 0.5, frame)
    splitter = FrameSplitter()
    assert splitter.feed(data[:10]) == []
    assert splitter.pending_bytes == 10
    assert splitter.feed(data[10 : HEADER_BYTES + 4]) == []
    assert splitter.pending_bytes == HEADER_BYTES + 4
    (out,) = splitter.feed(data[HEADER_BYTES + 4 :] + b"\x00garbage")
    assert isinstance(out, Frame)
    assert out.header.seq == 5
    assert np.array_equal(out.pixels, frame)
    assert splitter.pending_bytes == len(b"\x00garbage")


def test_garbage_before_a_frame_is_one_error_then_the_frame() -> None:
    frame = np.full((2, 3, 3), 9, np.uint8)
    bad_version = bytearray(encode_frame(1, 0.25, frame))
    bad_version[4] = 7  # a good magic, a bad header: an error of its own
    out = FrameSplitter().feed(b"\x01" * 60 + bytes(bad_version) + encode_frame(2, 0.5, frame))
    kinds = [type(item).__name__ for item in out]
    assert kinds == ["FrameError", "FrameError", "Frame"]
    assert "bad magic" in str(out[0])
    assert "version 7" in str(out[1])
    last = out[-1]
    assert isinstance(last, Frame)
    assert last.header.seq == 2
