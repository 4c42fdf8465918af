"""End-to-end protection of the motion frames, in the style of AUTOSAR E2E profile 1.

COMMAND, ALTER, STEP and ENABLE move the robot, so each carries, in data byte 0,
a CRC-8 and, in the low nibble of byte 1, a 4-bit rolling counter (the DBC's
``*_Crc`` and ``*_Counter`` signals). The CRC is profile 1's: CRC-8 SAE J1850
(polynomial 0x1D) with start and final-XOR values 0x00 (catalogue name
CRC-8/GSM-A, from ``crccheck``), over

* the data ID, low byte then high byte: here the frame's CAN ID (profile 1's
  "both bytes" data-ID mode), so a frame cannot masquerade as another;
* the session identity, our addition: the holder's client id and the session
  key the node drew at HELLO and sent in HELLO_ACK (never in a motion frame);
* the frame's *epoch*, our addition for freshness: how many times its sequence
  number has wrapped (COMMAND/ALTER: the full command number // 1024; STEP: the
  full step number // 256; 0 for frames without one), never sent: both ends count
  it, so a frame recorded a wrap ago fails the CRC where its seq and counter would
  pass (16 divides both moduli);
* the data bytes after the CRC byte.

A frame from a node that does not follow the scheme, or from a previous
session (a controller restarted under the same client id), fails the CRC.
The receiver's :class:`CounterWindow` accepts a counter one or two ahead of
the last frame of that ID it took (one frame lost), and refuses a repeated or
far-jumped one; a replay within a wrap passes CRC and counter only if its seq is
fresh, and the node refuses a stale seq without moving the counter's reference.
This is integrity and freshness, not authentication: CAN carries no sender
identity, the key crosses the bus in clear, and a node that reads HELLO_ACK can
still forge frames (docs/can.md; AUTOSAR SecOC is the real answer).
"""

from __future__ import annotations

from dataclasses import dataclass

import can
import crccheck.crc

__all__ = ["MAX_DELTA_COUNTER", "CounterWindow", "E2eSession", "crc8_p01"]

MAX_DELTA_COUNTER = 2
"""The largest counter step the receiver accepts (profile 1's MaxDeltaCounter): 2 = one
frame may be lost."""

_COUNTER_MODULUS = 16


def crc8_p01(data: bytes) -> int:
    """CRC-8 SAE J1850 with start value and final XOR 0x00 (E2E profile 1's), of ``data``."""
    return int(crccheck.crc.Crc8GsmA.calc(data))


@dataclass(frozen=True, slots=True)
class E2eSession:
    """The identity a session's motion frames are protected with.

    Args:
        client_id: the holder's client id, 1..255.
        key: the session key from HELLO_ACK, 0..255.
    """

    client_id: int
    key: int

    def crc(self, frame_id: int, data: bytes | bytearray, epoch: int = 0) -> int:
        """The CRC of a frame with CAN ID ``frame_id``, data ``data`` (byte 0 not used) and
        sequence epoch ``epoch`` (its low 32 bits: a COMMAND epoch repeats after 2^42
        commands)."""
        header = bytes((frame_id & 0xFF, (frame_id >> 8) & 0xFF, self.client_id, self.key))
        header += (epoch & 0xFFFFFFFF).to_bytes(4, "little")
        return crc8_p01(header + bytes(data[1:]))

    def protect(self, frame: can.Message, epoch: int = 0) -> can.Message:
        """``frame`` with its CRC written into data byte 0 (in place; returned)."""
        frame.data[0] = self.crc(frame.arbitration_id, frame.data, epoch)
        return frame

    def verify(self, frame: can.Message, epoch: int = 0) -> bool:
        """True if the CRC in data byte 0 of ``frame`` is this session's, at ``epoch``."""
        data = bytes(frame.data)
        return len(data) >= 2 and data[0] == self.crc(frame.arbitration_id, data, epoch)


class CounterWindow:
    """The receiver's E2E counter check, per CAN ID (reset for each session).

    The first frame of an ID sets the reference; after that a counter must be one
    to :data:`MAX_DELTA_COUNTER` ahead (modulo 16) of the last *accepted* one. A
    refused frame leaves the reference alone, so a forged frame in between does not
    throw the holder's stream off.
    """

    def __init__(self, max_delta: int = MAX_DELTA_COUNTER) -> None:
        self.max_delta = max_delta
        self._last: dict[int, int] = {}

    def accepts(self, frame_id: int, counter: int) -> bool:
        """True if ``counter`` may follow the last accepted counter of ``frame_id``."""
        last = self._last.get(frame_id)
        return last is None or 1 <= (counter - last) % _COUNTER_MODULUS <= self.max_delta

    def accept(self, frame_id: int, counter: int) -> None:
        """Make ``counter`` the reference of ``frame_id`` (its frame was applied)."""
        self._last[frame_id] = counter

    def reset(self) -> None:
        """Forget every reference (a new session)."""
        self._last.clear()
