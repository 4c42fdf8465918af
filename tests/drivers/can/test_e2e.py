"""The end-to-end protection of the motion frames: the CRC, the session identity, the counter."""

from __future__ import annotations

import can
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.can.codec import decode, encode
from drivers.can.e2e import MAX_DELTA_COUNTER, CounterWindow, E2eSession, crc8_p01
from drivers.can.messages import Step, VelocityCommand

SESSION = E2eSession(client_id=7, key=0xA5)


def test_the_crc_is_crc8_sae_j1850_with_zero_start_and_xor_as_profile_1() -> None:
    assert crc8_p01(b"123456789") == 0x37  # the catalogue check value of CRC-8/GSM-A
    assert crc8_p01(b"") == 0x00


def test_an_encoded_motion_frame_carries_its_sessions_crc_in_byte_0() -> None:
    frame = encode(VelocityCommand(12.5, -3.0, 0.0, counter=3, seq=41), e2e=SESSION)
    assert SESSION.verify(frame)
    header = bytes((frame.arbitration_id & 0xFF, frame.arbitration_id >> 8, 7, 0xA5, 0, 0, 0, 0))
    assert frame.data[0] == crc8_p01(header + bytes(frame.data[1:]))  # epoch 0
    back = decode(frame)
    assert isinstance(back, VelocityCommand)
    assert (back.counter, back.seq, back.crc) == (3, 41, frame.data[0])


def test_a_frame_of_another_sequence_epoch_fails_the_check() -> None:
    # command 1065 and command 41 have the same 10-bit seq and counter; only the epoch
    # (how often the seq wrapped, counted at both ends) tells them apart
    later = encode(VelocityCommand(1.0, 0.0, 0.0, counter=9, seq=41), e2e=SESSION, epoch=1)
    assert SESSION.verify(later, epoch=1)
    assert not SESSION.verify(later, epoch=0)
    far = encode(VelocityCommand(1.0, 0.0, 0.0, counter=9, seq=41), e2e=SESSION, epoch=256)
    assert not SESSION.verify(far, epoch=0)  # 256 wraps (~87 min at 50 Hz) later too


def test_another_client_id_key_or_frame_id_fails_the_check() -> None:
    frame = encode(VelocityCommand(1.0, 0.0, 0.0, counter=0, seq=1), e2e=SESSION)
    assert not E2eSession(8, 0xA5).verify(frame)  # another controller
    assert not E2eSession(7, 0xA4).verify(frame)  # a previous session of the same controller
    moved = can.Message(arbitration_id=0x110, data=frame.data, is_extended_id=False)
    assert not SESSION.verify(moved)  # the same bytes as an ALTER frame
    step = encode(Step(7, 3, counter=1), e2e=SESSION)
    assert SESSION.verify(step)
    assert not SESSION.verify(can.Message(arbitration_id=0x120, data=b"\x00", is_extended_id=False))


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 63), st.integers(0, 1023), st.integers(-8000, 8000))
def test_any_single_bit_flip_fails_the_check(bit: int, seq: int, vx_half_mm_s: int) -> None:
    frame = encode(
        VelocityCommand(vx_half_mm_s / 2.0, 0.0, 0.0, counter=seq % 16, seq=seq), e2e=SESSION
    )
    data = bytearray(frame.data)
    data[bit // 8] ^= 1 << (bit % 8)
    flipped = can.Message(arbitration_id=frame.arbitration_id, data=data, is_extended_id=False)
    assert not SESSION.verify(flipped)  # a CRC-8 detects every single-bit error


def test_the_counter_window_takes_one_or_two_ahead_and_refuses_repeats_and_jumps() -> None:
    window = CounterWindow()
    assert MAX_DELTA_COUNTER == 2
    assert window.accepts(0x100, 9)  # the first frame sets the reference
    window.accept(0x100, 9)
    assert not window.accepts(0x100, 9)  # repeated (a replay)
    assert window.accepts(0x100, 10)
    assert window.accepts(0x100, 11)  # one frame lost
    assert not window.accepts(0x100, 12)  # too far
    assert not window.accepts(0x100, 8)  # behind
    window.accept(0x100, 15)
    assert window.accepts(0x100, 0)  # wraps
    assert window.accepts(0x120, 4)  # each frame ID on its own
    window.reset()
    assert window.accepts(0x100, 15)
