"""Fuzz the hilbench/1 line decoder (drivers/socket/protocol.py ``decode``).

Contract: ``decode`` returns a message or raises MessageError, nothing else; a
message it returns encodes and decodes back to itself.

    .venv/bin/python fuzz/fuzz_socket_line.py -max_total_time=180 fuzz/corpus/socket_line
"""

from __future__ import annotations

import atheris

with atheris.instrument_imports():
    from drivers.socket.protocol import decode, encode
    from drivers.socket.tokens import MessageError

from _harness import check_refusal, run


def target(data: bytes) -> None:
    line = data.split(b"\n", 1)[0]
    try:
        message = decode(line)
    except MessageError as exc:
        check_refusal(exc)
        return
    again = decode(encode(message).rstrip(b"\n"))
    assert again == message, (message, again)


if __name__ == "__main__":
    run(target)
