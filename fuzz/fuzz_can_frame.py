"""Fuzz the CAN frame decoder (drivers/can/codec.py ``decode``) with every frame
shape: any 11- or 29-bit ID, DLC, data, and the remote/error/FD flags.

Contract: ``decode`` returns a message or raises FrameError, nothing else; a
message it returns encodes back to a frame that decodes to the same message
(an E2E-protected one gets a new CRC, so its ``crc`` field is left out).

    .venv/bin/python fuzz/fuzz_can_frame.py -max_total_time=180 fuzz/corpus/can_frame
"""

from __future__ import annotations

import dataclasses

import atheris

with atheris.instrument_imports():
    import can

    from drivers.can.codec import FrameError, decode, encode
    from drivers.can.e2e import E2eSession
    from drivers.can.messages import E2E_MESSAGES

from _harness import check_refusal, run

_SESSION = E2eSession(client_id=1, key=0)


def target(data: bytes) -> None:
    fdp = atheris.FuzzedDataProvider(data)
    flags = fdp.ConsumeIntInRange(0, 15)
    extended = bool(flags & 1)
    frame_id = fdp.ConsumeIntInRange(0, 0x1FFFFFFF if extended else 0x7FF)
    payload = fdp.ConsumeBytes(fdp.ConsumeIntInRange(0, 8))
    try:
        frame = can.Message(
            arbitration_id=frame_id,
            is_extended_id=extended,
            is_remote_frame=bool(flags & 2) and not flags & 4,
            is_error_frame=bool(flags & 4),
            is_fd=bool(flags & 8),
            data=payload,
            dlc=len(payload),
        )
    except ValueError:
        return  # python-can refuses to build it: not a frame the bus can carry
    try:
        message = decode(frame)
    except FrameError as exc:
        check_refusal(exc)
        return
    again = decode(encode(message, e2e=_SESSION))
    if isinstance(message, E2E_MESSAGES):
        again, message = dataclasses.replace(again, crc=0), dataclasses.replace(message, crc=0)
    assert again == message, message


if __name__ == "__main__":
    run(target)
