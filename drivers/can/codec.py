"""Frames of ``hilbench.dbc`` <-> ``can.Message``, through cantools, never by hand.

:func:`encode` and :func:`decode` are pure functions of a message (a dataclass
of :mod:`drivers.can.messages`) or a frame and the database (``database()``,
loaded once from the DBC shipped next to this module):

* encoding refuses a value outside its signal's DBC range (cantools' strict
  encoding) with :class:`FrameError` (a :class:`ProtocolError`), code
  ``OUT_OF_RANGE``; a motion frame (``E2E_MESSAGES``) is encoded only with its
  session's :class:`~drivers.can.e2e.E2eSession`, which writes its CRC;
* decoding refuses, with :class:`FrameError`, an extended, remote, error or FD
  frame (``BAD_FRAME``), a data length other than the DBC's (``BAD_LENGTH``),
  a signal outside its DBC range or a code not in its ``VAL_`` table
  (``OUT_OF_RANGE``); an ID the DBC does not define raises
  :class:`UnknownFrameError` (the bus may carry other devices' traffic).

Nothing else escapes: any frame decodes to a message or raises a ProtocolError.

The DBC also holds the timing: :func:`cycle_time_s` (``GenMsgCycleTime``),
:func:`consumer_timeout_s` and :func:`session_timeout_s` (the heartbeat's
``ConsumerTimeoutMs`` / ``SessionTimeoutMs``) and :func:`protocol_version`.
:class:`RollingCounter` and :class:`CounterCheck` are the 4-bit rolling counter
of the cyclic frames, on the sending and on the receiving side.
"""

from __future__ import annotations

import functools
import math
import typing
from enum import IntEnum
from pathlib import Path
from typing import Any

import can
import cantools
from cantools.database.can import Database
from cantools.database.can import Message as DbcMessage

from hil_bench.errors import ProtocolError

from .e2e import E2eSession
from .messages import ALL_MESSAGES, E2E_MESSAGES, CanMessage, ErrorCode, Heartbeat

__all__ = [
    "DBC_PATH",
    "CounterCheck",
    "FrameError",
    "RollingCounter",
    "UnknownFrameError",
    "consumer_timeout_s",
    "cycle_time_s",
    "database",
    "decode",
    "encode",
    "frame_id",
    "protocol_version",
    "session_timeout_s",
]

DBC_PATH = Path(__file__).with_name("hilbench.dbc")
"""The DBC file shipped with the package."""

_BY_NAME: dict[str, Any] = {cls.DBC_NAME: cls for cls in ALL_MESSAGES}


class FrameError(ProtocolError):
    """A frame or a value the DBC does not allow; ``code`` says what, for the ERROR reply."""

    def __init__(self, message: str, code: ErrorCode, frame_id: int) -> None:
        super().__init__(message)
        self.code = code
        self.frame_id = frame_id


class UnknownFrameError(FrameError):
    """A frame ID the DBC does not define."""


@functools.cache
def database(path: Path = DBC_PATH) -> Database:
    """The cantools database of ``path`` (strict: overlapping signals refused), loaded once."""
    db = cantools.database.load_file(str(path), strict=True)
    if not isinstance(db, Database):
        raise ProtocolError(f"{path} is not a CAN database")
    return db


def _spec(db: Database, name: str) -> DbcMessage:
    return db.get_message_by_name(name)


def frame_id(cls: type[Any], db: Database | None = None) -> int:
    """The CAN ID of a message class (from the DBC)."""
    return int(_spec(db or database(), cls.DBC_NAME).frame_id)


def cycle_time_s(cls: type[Any], db: Database | None = None) -> float | None:
    """``GenMsgCycleTime`` of a message class, s; None for an event frame."""
    ms = _spec(db or database(), cls.DBC_NAME).cycle_time
    return None if ms is None else ms / 1000.0


def _heartbeat_attribute_s(name: str, db: Database | None) -> float:
    specifics = _spec(db or database(), Heartbeat.DBC_NAME).dbc
    if specifics is None or name not in specifics.attributes:
        raise ProtocolError(f"the DBC defines no {name} for {Heartbeat.DBC_NAME}")
    return float(specifics.attributes[name].value) / 1000.0


def consumer_timeout_s(db: Database | None = None) -> float:
    """The heartbeat's ``ConsumerTimeoutMs``, s: the node stops the robot after this."""
    return _heartbeat_attribute_s("ConsumerTimeoutMs", db)


def session_timeout_s(db: Database | None = None) -> float:
    """The heartbeat's ``SessionTimeoutMs``, s: a silent holder may be replaced after this."""
    return _heartbeat_attribute_s("SessionTimeoutMs", db)


def protocol_version(db: Database | None = None) -> int:
    """The database's ``ProtocolVersion`` attribute."""
    specifics = (db or database()).dbc
    if specifics is None or "ProtocolVersion" not in specifics.attributes:
        raise ProtocolError("the DBC defines no ProtocolVersion")
    return int(specifics.attributes["ProtocolVersion"].value)


@functools.cache
def _field_types(cls: Any) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _raw(value: object) -> int | float:
    if isinstance(value, bool | IntEnum):
        return int(value)
    if isinstance(value, int | float):
        return value
    raise TypeError(f"{value!r} is not a number")


def encode(
    msg: CanMessage,
    db: Database | None = None,
    *,
    e2e: E2eSession | None = None,
    epoch: int = 0,
) -> can.Message:
    """A classic CAN frame for ``msg``; :class:`FrameError` if a value is out of its DBC range.

    A motion frame (``E2E_MESSAGES``) needs ``e2e``, its session's identity: its CRC
    (byte 0) is computed over the rest and its sequence ``epoch`` and written in;
    ``msg.crc`` is ignored.
    """
    db = db or database()
    spec = _spec(db, msg.DBC_NAME)
    protected = isinstance(msg, E2E_MESSAGES)
    if protected and e2e is None:
        raise FrameError(
            f"{msg.DBC_NAME}: a motion frame needs the session's E2E identity",
            ErrorCode.BAD_FRAME,
            spec.frame_id,
        )
    try:
        values = {signal: _raw(getattr(msg, field)) for field, signal in msg.SIGNALS}
        data = spec.encode(values, scaling=True, strict=True)
    except (cantools.database.EncodeError, ValueError, TypeError, OverflowError, KeyError) as exc:
        raise FrameError(f"{msg.DBC_NAME}: {exc}", ErrorCode.OUT_OF_RANGE, spec.frame_id) from None
    frame = can.Message(arbitration_id=spec.frame_id, data=data, is_extended_id=False)
    return e2e.protect(frame, epoch) if e2e is not None and protected else frame


def _check_range(spec: DbcMessage, values: dict[str, Any]) -> None:
    for signal in spec.signals:
        value = values[signal.name]
        if not isinstance(value, int | float) or not math.isfinite(value):
            raise FrameError(
                f"{spec.name}: {signal.name} = {value!r}", ErrorCode.OUT_OF_RANGE, spec.frame_id
            )
        tol = abs(signal.scale) / 2.0
        low, high = signal.minimum, signal.maximum
        if (low is not None and value < low - tol) or (high is not None and value > high + tol):
            raise FrameError(
                f"{spec.name}: {signal.name} = {value} outside [{low}, {high}]",
                ErrorCode.OUT_OF_RANGE,
                spec.frame_id,
            )
        if signal.choices is not None and int(value) not in signal.choices:
            raise FrameError(
                f"{spec.name}: {signal.name} = {value} is not a defined code",
                ErrorCode.OUT_OF_RANGE,
                spec.frame_id,
            )


def _convert(kind: Any, value: Any) -> Any:
    if kind is bool:
        return bool(value)
    if kind is int:
        return int(value)
    if kind is float:
        return float(value)
    return kind(int(value))  # an IntEnum code table


def decode(frame: can.Message, db: Database | None = None) -> CanMessage:
    """The message in ``frame``; :class:`FrameError` (a ProtocolError) if the DBC refuses it."""
    db = db or database()
    fid = int(frame.arbitration_id)
    if frame.is_extended_id or frame.is_remote_frame or frame.is_error_frame or frame.is_fd:
        raise FrameError(
            f"frame 0x{fid:x}: not a classic data frame with an 11-bit ID", ErrorCode.BAD_FRAME, fid
        )
    try:
        spec = db.get_message_by_frame_id(fid)
    except KeyError:
        raise UnknownFrameError(
            f"frame 0x{fid:x}: not in the DBC", ErrorCode.BAD_FRAME, fid
        ) from None
    data = bytes(frame.data)
    if len(data) != spec.length or frame.dlc != spec.length:
        raise FrameError(
            f"{spec.name}: {len(data)} data bytes (DLC {frame.dlc}), the DBC says {spec.length}",
            ErrorCode.BAD_LENGTH,
            fid,
        )
    try:
        values = spec.decode(data, decode_choices=False, scaling=True)
    except (cantools.database.DecodeError, ValueError, KeyError) as exc:
        raise FrameError(f"{spec.name}: {exc}", ErrorCode.BAD_FRAME, fid) from None
    if not isinstance(values, dict):
        raise FrameError(f"{spec.name}: not a plain message", ErrorCode.BAD_FRAME, fid)
    _check_range(spec, values)
    cls = _BY_NAME[spec.name]
    types = _field_types(cls)
    kwargs = {field: _convert(types[field], values[signal]) for field, signal in cls.SIGNALS}
    message: CanMessage = cls(**kwargs)
    return message


class RollingCounter:
    """The sender's 4-bit rolling counter, one per cyclic frame: 0, 1, ..., 15, 0, ..."""

    def __init__(self, modulus: int = 16) -> None:
        self.modulus = modulus
        self._next = 0

    def next(self) -> int:
        """The counter value for the next frame."""
        value = self._next
        self._next = (value + 1) % self.modulus
        return value


class CounterCheck:
    """The receiver's check of rolling counters, per CAN ID.

    A counter that is not the previous one plus one (modulo 16) is counted in
    ``errors`` (a frame skipped, repeated or out of order); the first frame of
    an ID (or after :meth:`reset`) sets the reference.
    """

    def __init__(self, modulus: int = 16) -> None:
        self.modulus = modulus
        self.errors = 0
        self._last: dict[int, int] = {}

    def check(self, frame_id: int, counter: int) -> bool:
        """True if ``counter`` follows the last one of ``frame_id``."""
        last = self._last.get(frame_id)
        self._last[frame_id] = counter
        if last is None or counter == (last + 1) % self.modulus:
            return True
        self.errors += 1
        return False

    def reset(self) -> None:
        """Forget the references (a new session)."""
        self._last.clear()
