"""Write the seed corpora under fuzz/corpus/ from real encodings (run once; the
files are committed). ``.venv/bin/python fuzz/make_corpus.py``"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from drivers.camera.stream import PNG, encode_frame
from drivers.can.codec import database

HERE = Path(__file__).parent / "corpus"

SOCKET_LINES = [
    b"HELLO 1 0.0 hilbench/1 lockstep 0.02",
    b"HELLO 1 0.0 hilbench/1 realtime 0.016",
    b"ENABLE 2 0.0",
    b"VEL 3 0.02 12.5 -3.25 0",
    b"ALTER 4 0.04 0.1 0.2 0",
    b"STEP 5 0.06",
    b"STATE? 6 0.08",
    b"DISABLE 7 0.1",
    b"BYE 8 0.12",
    b"ACK 9 0.0 3",
    b"ERR 1 0.0 -1 MALFORMED whatever text",
    b"STATE 3 0.5 -1 t=0.02 hand_mm=1.0,2.0,3.0 joints=- status=3 applied=2 applied_t=0.02",
    b"CHALLENGE 1 0.0 00112233445566778899aabbccddeeff",
    b"AUTH 2 0.0 " + b"ab" * 32,
]


def _write(folder: str, blobs: list[bytes]) -> None:
    out = HERE / folder
    out.mkdir(parents=True, exist_ok=True)
    for blob in blobs:
        (out / hashlib.sha1(blob).hexdigest()[:16]).write_bytes(blob)


def main() -> None:
    _write("socket_line", SOCKET_LINES)
    frame = np.zeros((4, 6, 3), dtype=np.uint8)
    frame[1:3, 2:4] = (255, 0, 0)
    _write("camera_header", [encode_frame(1, 0.5, frame), encode_frame(2, 1.0, frame, PNG)])
    can_seeds = []
    for spec in database().messages:  # flags byte 0 (classic, 11-bit), the ID, the length, zeros
        can_seeds.append(
            bytes([0]) + spec.frame_id.to_bytes(2, "little") + bytes([spec.length] + [0] * 8)
        )
    _write("can_frame", can_seeds)


if __name__ == "__main__":
    main()
