"""The camera stream's wire format ``HBCF`` v1: a 28-byte header, then the payload.

Every frame on the stream is one header followed by ``payload_bytes`` of
payload. The header, big-endian (network order), byte by byte::

    offset size type     field
     0      4   bytes    magic          b"HBCF"
     4      1   uint8    version        1
     5      1   uint8    encoding       0 raw RGB (H*W*3 bytes, row 0 at the top), 1 PNG
     6      2   uint16   reserved       0 (a receiver refuses anything else)
     8      4   uint32   seq            frame number, 0, 1, 2, ... per camera connection
    12      8   float64  capture_s      capture time, s (the plant's time for the simulation)
    20      2   uint16   width_px       1 .. 8192
    22      2   uint16   height_px      1 .. 8192
    24      4   uint32   payload_bytes  raw: exactly W*H*3; PNG: 1 .. W*H*3 + 64 KiB

Everything here is a pure function; whatever the bytes, decoding raises nothing
but :class:`~hil_bench.errors.ProtocolError`, whose message says what was wrong
and where (``offset``/``frame``). :class:`FrameSplitter` cuts a byte stream into
frames, skipping bad ones (it resynchronises on the next magic) and saying why.
"""

from __future__ import annotations

import math
import struct
import zlib
from dataclasses import dataclass

import numpy as np

from hil_bench.errors import ProtocolError
from hil_bench.types import FrameU8

__all__ = [
    "ENCODINGS",
    "HEADER",
    "HEADER_BYTES",
    "MAGIC",
    "MAX_SIDE_PX",
    "PNG",
    "RAW",
    "VERSION",
    "FrameError",
    "FrameHeader",
    "FrameSplitter",
    "decode_header",
    "decode_payload",
    "encode_frame",
    "encode_frame_parts",
    "encode_header",
]

MAGIC = b"HBCF"
VERSION = 1
RAW, PNG = 0, 1
ENCODINGS = {"raw": RAW, "png": PNG}
HEADER = struct.Struct("!4sBBHIdHHI")
HEADER_BYTES = HEADER.size  # 28
MAX_SIDE_PX = 8192
PNG_SLACK_BYTES = 65536  # a PNG may be a little larger than the raw pixels
MAX_SEQ = 2**32 - 1


class FrameError(ProtocolError):
    """A bad frame; ``part`` says which part was wrong: ``"header"`` or ``"payload"``."""

    def __init__(self, part: str, text: str) -> None:
        super().__init__(text)
        self.part = part


def _bad_header(text: str) -> FrameError:
    return FrameError("header", text)


def _bad_payload(text: str) -> FrameError:
    return FrameError("payload", text)


@dataclass(frozen=True, slots=True)
class FrameHeader:
    """One frame's header (see the module docstring for the bytes)."""

    seq: int
    capture_s: float
    width_px: int
    height_px: int
    encoding: int
    payload_bytes: int

    @property
    def raw_bytes(self) -> int:
        """Size of the decoded RGB pixels, bytes."""
        return self.width_px * self.height_px * 3


def _check(header: FrameHeader, where: str) -> FrameHeader:
    if header.encoding not in (RAW, PNG):
        raise _bad_header(f"camera frame {where}: unknown encoding {header.encoding}")
    for name, side in (("width", header.width_px), ("height", header.height_px)):
        if not 1 <= side <= MAX_SIDE_PX:
            raise _bad_header(
                f"camera frame {where}: impossible {name} {side} px (1..{MAX_SIDE_PX})"
            )
    if not 0 <= header.seq <= MAX_SEQ:
        raise _bad_header(f"camera frame {where}: seq {header.seq} outside 0..{MAX_SEQ}")
    if not math.isfinite(header.capture_s):
        raise _bad_header(
            f"camera frame {where}: capture time {header.capture_s!r} s is not finite"
        )
    raw = header.raw_bytes
    if header.encoding == RAW and header.payload_bytes != raw:
        raise _bad_header(
            f"camera frame {where}: raw payload of {header.payload_bytes} bytes "
            f"for {header.width_px}x{header.height_px} px (needs {raw})"
        )
    if header.encoding == PNG and not 1 <= header.payload_bytes <= raw + PNG_SLACK_BYTES:
        raise _bad_header(
            f"camera frame {where}: PNG payload of {header.payload_bytes} bytes "
            f"is impossible for {header.width_px}x{header.height_px} px"
        )
    return header


def encode_header(header: FrameHeader) -> bytes:
    """The 28 header bytes; ProtocolError if a field is out of range."""
    _check(header, f"seq {header.seq}")
    return HEADER.pack(
        MAGIC,
        VERSION,
        header.encoding,
        0,
        header.seq,
        header.capture_s,
        header.width_px,
        header.height_px,
        header.payload_bytes,
    )


def decode_header(data: bytes, *, offset: int = 0) -> FrameHeader:
    """The header at the start of ``data``; ``offset`` (of ``data`` in the stream) names where.

    Raises:
        ProtocolError: fewer than 28 bytes (truncated), a wrong magic, version or
            reserved field, or a field out of range.
    """
    where = f"at offset {offset}"
    if len(data) < HEADER_BYTES:
        raise _bad_header(
            f"camera frame {where}: truncated header ({len(data)} of {HEADER_BYTES} bytes)"
        )
    magic, version, encoding, reserved, seq, capture_s, width, height, size = HEADER.unpack_from(
        data
    )
    if magic != MAGIC:
        raise _bad_header(f"camera frame {where}: bad magic {magic!r} (expected {MAGIC!r})")
    if version != VERSION:
        raise _bad_header(f"camera frame {where}: version {version} (this reader speaks {VERSION})")
    if reserved != 0:
        raise _bad_header(f"camera frame {where}: reserved field is {reserved}, not 0")
    return _check(FrameHeader(seq, capture_s, width, height, encoding, size), where)


def encode_frame(seq: int, capture_s: float, frame: FrameU8, encoding: int = RAW) -> bytes:
    """Header + payload of an (H, W, 3) uint8 RGB frame."""
    header, payload = encode_frame_parts(seq, capture_s, frame, encoding)
    return header + bytes(payload)


def encode_frame_parts(
    seq: int, capture_s: float, frame: FrameU8, encoding: int = RAW
) -> tuple[bytes, memoryview]:
    """The header and the payload of an (H, W, 3) uint8 RGB frame, apart: a raw payload
    is a view of ``frame``'s own pixels (no copy; valid while ``frame`` is unchanged)."""
    if frame.dtype != np.uint8 or frame.ndim != 3 or frame.shape[2] != 3:
        raise ProtocolError(
            f"camera frame seq {seq}: expected (H, W, 3) uint8, got {frame.shape} {frame.dtype}"
        )
    height, width = int(frame.shape[0]), int(frame.shape[1])
    if encoding == PNG:
        import cv2  # (on first use: a raw stream, or an analytic run, never loads OpenCV)

        # (cvtColor, not a strided numpy copy: it runs without the GIL)
        ok, buffer = cv2.imencode(".png", cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
        if not ok:
            raise ProtocolError(f"camera frame seq {seq}: PNG encoding failed")
        payload = buffer.data.cast("B")
    else:
        payload = np.ascontiguousarray(frame).data.cast("B")
    header = FrameHeader(seq, float(capture_s), width, height, encoding, len(payload))
    return encode_header(header), payload


def decode_payload(header: FrameHeader, payload: bytes | memoryview) -> FrameU8:
    """The (H, W, 3) uint8 RGB frame of ``payload``; ProtocolError if it does not fit the header.

    The frame is a copy: ``payload`` may be a view of a buffer that is reused."""
    where = f"seq {header.seq}"
    if len(payload) != header.payload_bytes:
        raise _bad_payload(
            f"camera frame {where}: truncated payload "
            f"({len(payload)} of {header.payload_bytes} bytes)"
        )
    shape = (header.height_px, header.width_px, 3)
    if header.encoding == RAW:
        raw: FrameU8 = np.frombuffer(payload, dtype=np.uint8).reshape(shape).copy()
        return raw
    data = payload if isinstance(payload, bytes) else bytes(payload)
    _check_png(header, data, where)
    import cv2

    decoded = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_COLOR)
    if decoded is None:
        raise _bad_payload(f"camera frame {where}: the PNG payload does not decode")
    if decoded.shape != shape:
        raise _bad_payload(
            f"camera frame {where}: PNG of {decoded.shape[1]}x{decoded.shape[0]}"
            f" px, header says {header.width_px}x{header.height_px}"
        )
    rgb: FrameU8 = np.ascontiguousarray(np.asarray(decoded, dtype=np.uint8)[:, :, ::-1])
    return rgb


_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_PNG_CHUNK = struct.Struct(">I4s")


def _check_png(header: FrameHeader, payload: bytes, where: str) -> None:
    """Refuse a PNG payload before the decoder sees it unless its chunks are whole
    and intact (length within the payload, CRC-32 right), its IHDR comes first and
    gives the header's size, and it ends with IEND. A corrupted chunk otherwise made
    OpenCV's decoder allocate gigabytes for an 88-byte payload (found by fuzzing)."""
    if not payload.startswith(_PNG_SIGNATURE):
        raise _bad_payload(f"camera frame {where}: the payload is not a PNG (no signature)")
    at = len(_PNG_SIGNATURE)
    first = True
    while True:
        if at + _PNG_CHUNK.size + 4 > len(payload):
            raise _bad_payload(f"camera frame {where}: PNG chunk at byte {at} is cut short")
        length, kind = _PNG_CHUNK.unpack_from(payload, at)
        end = at + _PNG_CHUNK.size + length
        if end + 4 > len(payload):
            raise _bad_payload(
                f"camera frame {where}: PNG chunk {kind!r} at byte {at} claims {length} bytes,"
                f" {len(payload) - at - 12} are left"
            )
        (crc,) = struct.unpack_from(">I", payload, end)
        if zlib.crc32(payload[at + 4 : end]) != crc:
            raise _bad_payload(f"camera frame {where}: PNG chunk {kind!r} at byte {at}: bad CRC")
        if first:
            if kind != b"IHDR" or length != 13:
                raise _bad_payload(f"camera frame {where}: PNG does not start with its IHDR")
            width, height = struct.unpack_from(">II", payload, at + _PNG_CHUNK.size)
            if (width, height) != (header.width_px, header.height_px):
                raise _bad_payload(
                    f"camera frame {where}: PNG of {width}x{height} px,"
                    f" header says {header.width_px}x{header.height_px}"
                )
            first = False
        at = end + 4
        if kind == b"IEND":
            return


@dataclass(frozen=True, slots=True)
class Frame:
    """A decoded frame: its header and the (H, W, 3) uint8 RGB pixels."""

    header: FrameHeader
    pixels: FrameU8


class FrameSplitter:
    """Cuts a byte stream into frames; a bad frame becomes a ProtocolError in the output.

    After a bad header the splitter drops one byte and searches for the next
    magic (resynchronisation: one error per bad header or run of garbage); after
    a bad payload (the header was fine) it skips that payload.
    :attr:`pending_bytes` left at the end of a stream are a truncated frame.

    A reader gives it bytes either way: :meth:`feed` with bytes it has, or
    :meth:`read_buffer` then :meth:`commit`, which let a socket's ``recv_into``
    write a frame's pixels straight into the frame's own array (no copy made with
    the GIL held: the reader thread of a 50 Hz controller took 1-3 ms of it a frame
    with ``recv`` and copies).
    """

    def __init__(self) -> None:
        self._buffer = bytearray()  # the next header's bytes so far (never payload)
        self._scratch = bytearray(HEADER_BYTES)
        self._offset = 0  # stream offset of the buffer's first byte
        self._lost = False  # searching for the next magic after a bad header
        self._header: FrameHeader | None = None  # the frame whose payload is coming
        self._payload = np.empty(0, dtype=np.uint8)  # (its bytes, filled so far)
        self._filled = 0

    @property
    def pending_bytes(self) -> int:
        """Bytes held that do not yet make a whole frame."""
        held = HEADER_BYTES + self._filled if self._header is not None else 0
        return len(self._buffer) + held

    def read_buffer(self) -> memoryview:
        """Where the stream's next bytes go, as many as the splitter wants now: the rest
        of the coming frame's payload, or of the next header. Pass how many were written
        to :meth:`commit`."""
        if self._header is not None:
            return self._payload.data[self._filled :]
        return memoryview(self._scratch)[: HEADER_BYTES - len(self._buffer)]

    def commit(self, count: int) -> list[Frame | ProtocolError]:
        """``count`` bytes were written to the last :meth:`read_buffer`; the frames
        (and errors) they complete, in order."""
        out: list[Frame | ProtocolError] = []
        if self._header is not None:
            self._filled += count
            if self._filled == self._header.payload_bytes:
                out.append(self._finish())
            return out
        self._buffer += self._scratch[:count]
        if len(self._buffer) < HEADER_BYTES:
            return out
        try:
            header = decode_header(bytes(self._buffer), offset=self._offset)
        except ProtocolError as exc:
            if not self._lost or self._buffer[:4] == MAGIC:  # not one error per garbage byte
                out.append(exc)
            self._lost = True
            self._resync()
            return out
        self._lost = False
        self._drop(HEADER_BYTES)
        # (np.empty: a header claiming a huge payload reserves, but touches, nothing)
        self._header, self._payload, self._filled = (
            header, np.empty(header.payload_bytes, dtype=np.uint8), 0
        )  # fmt: skip
        return out

    def feed(self, data: bytes) -> list[Frame | ProtocolError]:
        """Add ``data``; the frames (and errors) it completes, in order."""
        out: list[Frame | ProtocolError] = []
        with memoryview(data) as rest:
            at = 0
            while at < len(rest):
                target = self.read_buffer()
                count = min(len(target), len(rest) - at)
                target[:count] = rest[at : at + count]
                at += count
                out += self.commit(count)
        return out

    def _finish(self) -> Frame | ProtocolError:
        """The coming frame's payload is all here: the frame, or why it is refused."""
        header, payload = self._header, self._payload
        assert header is not None
        self._header, self._payload, self._filled = None, np.empty(0, dtype=np.uint8), 0
        self._offset += header.payload_bytes
        if header.encoding == RAW:  # the bytes are the frame's own array: no copy
            pixels: FrameU8 = payload.reshape(header.height_px, header.width_px, 3)
            return Frame(header, pixels)
        try:  # (a bytes copy: a PNG that fails to decode raises with its payload in the
            # traceback, and a view of the buffer there would pin it)
            return Frame(header, decode_payload(header, payload.tobytes()))
        except ProtocolError as exc:
            return exc

    def _drop(self, count: int) -> None:
        del self._buffer[:count]
        self._offset += count

    def _resync(self) -> None:
        found = self._buffer.find(MAGIC, 1)
        self._drop(found if found > 0 else max(1, len(self._buffer) - len(MAGIC) + 1))
