"""The DBC and its codec: priorities, sizes, timing attributes, round trips, refusals."""

from __future__ import annotations

import contextlib
import dataclasses
import math
import typing
from enum import IntEnum
from typing import Any

import can
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.can.codec import (
    CounterCheck,
    FrameError,
    RollingCounter,
    UnknownFrameError,
    consumer_timeout_s,
    cycle_time_s,
    database,
    decode,
    encode,
    frame_id,
)
from drivers.can.e2e import E2eSession
from drivers.can.messages import (
    ALL_MESSAGES,
    E2E_MESSAGES,
    ErrorCode,
    Heartbeat,
    NodeStatus,
    StateStatus,
    Stop,
    VelocityCommand,
)
from hil_bench.errors import ProtocolError

DB = database()
SESSION = E2eSession(client_id=1, key=0x5A)


def test_stop_has_the_highest_priority_and_ids_are_unique_standard_ids() -> None:
    ids = [m.frame_id for m in DB.messages]
    assert len(set(ids)) == len(ids)
    assert min(ids) == frame_id(Stop)
    assert all(
        0 <= i < 0x800 and not m.is_extended_frame for i, m in zip(ids, DB.messages, strict=True)
    )
    names = [m.name for m in sorted(DB.messages, key=lambda m: m.frame_id)]
    assert names[:3] == ["STOP", "ENABLE", "ERROR"]
    assert names.index("COMMAND") < names.index("STATE_STATUS") < names.index("CTRL_HEARTBEAT")


def test_every_frame_is_a_classic_frame_of_at_most_8_bytes() -> None:
    for message in DB.messages:
        assert 0 < message.length <= 8, message.name
        assert sum(s.length for s in message.signals) <= 8 * message.length


def test_every_cyclic_frame_has_a_cycle_time_and_a_rolling_counter() -> None:
    cyclic = [m for m in DB.messages if m.send_type == "Cyclic"]
    assert {m.name for m in cyclic} >= {"COMMAND", "STATE_STATUS", "CTRL_HEARTBEAT", "NODE_STATUS"}
    for message in cyclic:
        assert (message.cycle_time or 0) > 0, message.name
        counters = [s for s in message.signals if s.name.endswith("_Counter")]
        assert [c.length for c in counters] == [4], message.name


def test_the_heartbeat_consumer_timeout_comes_from_the_dbc() -> None:
    hb = DB.get_message_by_name("CTRL_HEARTBEAT")
    assert consumer_timeout_s() == hb.dbc.attributes["ConsumerTimeoutMs"].value / 1000.0
    assert consumer_timeout_s() > cycle_time_s(Heartbeat) > 0  # type: ignore[operator]
    assert cycle_time_s(Stop) is None


def test_every_message_class_matches_its_dbc_signals() -> None:
    for cls in ALL_MESSAGES:
        signals = {s.name for s in DB.get_message_by_name(cls.DBC_NAME).signals}
        assert {sig for _, sig in cls.SIGNALS} == signals, cls.__name__
        assert [f for f, _ in cls.SIGNALS] == [f.name for f in dataclasses.fields(cls)]


# -- round trips ----------------------------------------------------------------------------
def _value(kind: Any, signal: Any) -> st.SearchStrategy[Any]:
    if kind is bool:
        return st.booleans()
    if isinstance(kind, type) and issubclass(kind, IntEnum):
        return st.sampled_from([kind(c) for c in signal.choices])
    low, high = float(signal.minimum), float(signal.maximum)
    if kind is int:
        return st.integers(int(low), int(high))
    return st.floats(low, high, allow_nan=False)


@st.composite
def any_message(draw: st.DrawFn) -> Any:
    cls = draw(st.sampled_from(ALL_MESSAGES))
    spec = DB.get_message_by_name(cls.DBC_NAME)
    types = typing.get_type_hints(cls)
    kwargs = {f: draw(_value(types[f], spec.get_signal_by_name(s))) for f, s in cls.SIGNALS}
    return cls(**kwargs)


@settings(max_examples=400, deadline=None)
@given(any_message())
def test_a_message_round_trips_within_its_scaling_resolution(msg: Any) -> None:
    frame = encode(msg, e2e=SESSION)
    assert not frame.is_extended_id
    assert len(frame.data) <= 8
    back = decode(frame)
    assert type(back) is type(msg)
    protected = isinstance(msg, E2E_MESSAGES)
    assert SESSION.verify(frame) or not protected
    spec = DB.get_message_by_name(msg.DBC_NAME)
    for field, signal in msg.SIGNALS:
        if field == "crc" and protected:  # written by encode, not taken from msg
            assert back.crc == frame.data[0]
            continue
        scale = spec.get_signal_by_name(signal).scale
        sent, got = getattr(msg, field), getattr(back, field)
        assert math.isclose(sent, got, abs_tol=scale / 2 + 1e-9), (field, sent, got)


def test_a_value_outside_its_dbc_range_is_refused_on_encode() -> None:
    for vx in (4000.5 + 1, -4100.0, math.nan, math.inf):
        with pytest.raises(ProtocolError) as info:
            encode(VelocityCommand(vx, 0.0, 0.0, counter=0, seq=1), e2e=SESSION)
        assert info.value.code is ErrorCode.OUT_OF_RANGE  # type: ignore[attr-defined]
    for bad in (
        VelocityCommand(1.0, 0.0, 0.0, counter=16, seq=1),
        VelocityCommand(1.0, 0.0, 0.0, counter=0, seq=1024),
    ):
        with pytest.raises(ProtocolError):
            encode(bad, e2e=SESSION)


def test_a_motion_frame_is_not_encoded_without_its_session_identity() -> None:
    with pytest.raises(FrameError, match="E2E"):
        encode(VelocityCommand(1.0, 0.0, 0.0, counter=0, seq=1))


def test_truncated_oversized_unknown_and_odd_frames_are_refused_on_decode() -> None:
    good = encode(VelocityCommand(1.0, 2.0, 3.0, counter=1, seq=2), e2e=SESSION)
    cases = {
        "truncated": can.Message(
            arbitration_id=good.arbitration_id, data=good.data[:5], is_extended_id=False
        ),
        "extended": can.Message(arbitration_id=good.arbitration_id, data=good.data),
        "remote": can.Message(
            arbitration_id=good.arbitration_id, is_remote_frame=True, dlc=8, is_extended_id=False
        ),
        "short status": can.Message(
            arbitration_id=frame_id(NodeStatus), data=b"\0", is_extended_id=False
        ),
    }
    for name, frame in cases.items():
        with pytest.raises(FrameError):
            decode(frame)
        assert name
    with pytest.raises(UnknownFrameError):
        decode(can.Message(arbitration_id=0x7FF, data=b"", is_extended_id=False))


def test_a_code_outside_its_value_table_is_refused_on_decode() -> None:
    spec = DB.get_message_by_name("STATE_STATUS")
    values = {s.name: 0 for s in spec.signals}
    values["Status_StopReason"] = 15  # fits the 4 bits, not in VAL_
    data = spec.encode(values, strict=False)
    with pytest.raises(FrameError, match=r"outside|not a defined code"):
        decode(can.Message(arbitration_id=spec.frame_id, data=data, is_extended_id=False))
    assert spec.name == StateStatus.DBC_NAME


@settings(max_examples=1500, deadline=None)
@given(
    st.integers(0, 0x7FF) | st.sampled_from([m.frame_id for m in DB.messages]),
    st.binary(max_size=8),
    st.booleans(),
)
def test_random_frames_decode_or_raise_only_protocol_error(
    fid: int, data: bytes, extended: bool
) -> None:
    frame = can.Message(arbitration_id=fid, data=data, is_extended_id=extended)
    with contextlib.suppress(ProtocolError):
        decode(frame)


def test_rolling_counters_wrap_and_skips_or_repeats_are_counted() -> None:
    counter = RollingCounter()
    values = [counter.next() for _ in range(18)]
    assert values[:3] == [0, 1, 2]
    assert values[15:] == [15, 0, 1]
    check = CounterCheck()
    assert all(check.check(0x100, v) for v in values)
    assert check.errors == 0
    check.check(0x100, 3)  # skipped 2
    check.check(0x100, 3)  # repeated
    assert check.errors == 2
