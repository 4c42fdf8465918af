"""Fuzz the HBCF/1 camera-stream decoder (drivers/camera/stream.py).

Contract: ``decode_header`` and ``decode_payload`` return a header and an
(H, W, 3) uint8 frame or raise ProtocolError, nothing else.

    .venv/bin/python fuzz/fuzz_camera_header.py -max_total_time=180 fuzz/corpus/camera_header
"""

from __future__ import annotations

import atheris

with atheris.instrument_imports():
    from drivers.camera.stream import HEADER_BYTES, decode_header, decode_payload
    from hil_bench.errors import ProtocolError

from _harness import check_refusal, run


def target(data: bytes) -> None:
    try:
        header = decode_header(data)
    except ProtocolError as exc:
        check_refusal(exc)
        return
    payload = data[HEADER_BYTES : HEADER_BYTES + header.payload_bytes]
    try:
        frame = decode_payload(header, payload)
    except ProtocolError as exc:
        check_refusal(exc)
        return
    assert frame.shape == (header.height_px, header.width_px, 3), frame.shape
    assert frame.dtype.name == "uint8"


if __name__ == "__main__":
    run(target)
