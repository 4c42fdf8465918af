"""The code tables of ``hilbench.dbc`` (its ``VAL_`` lines) as ``IntEnum`` classes."""

from __future__ import annotations

from enum import IntEnum

__all__ = ["ErrorCode", "HelloMode", "NodeMode", "StopReason"]


class HelloMode(IntEnum):
    """``Hello_Mode``: open a real-time or lockstep session, or close it."""

    REALTIME = 0
    LOCKSTEP = 1
    BYE = 2


class NodeMode(IntEnum):
    """``Node_Mode``: what session the node is running."""

    IDLE = 0
    REALTIME = 1
    LOCKSTEP = 2


class ErrorCode(IntEnum):
    """``Error_Code``: why the node refused a frame."""

    BUSY = 1
    BAD_LENGTH = 2
    OUT_OF_RANGE = 3
    BAD_FRAME = 4
    STALE_SEQ = 5
    NOT_ENABLED = 6
    NO_SESSION = 7
    BAD_VALUE = 8
    BAD_CONFIG = 9
    NOT_HOLDER = 10
    INTERNAL = 11
    SEQ_JUMP = 12
    BAD_CRC = 13
    BAD_COUNTER = 14


class StopReason(IntEnum):
    """``Status_StopReason`` / ``Node_StopReason``: why the robot is stopped."""

    NONE = 0
    CONTROLLER = 1
    WATCHDOG = 2
    HEARTBEAT = 3
    STOP_FRAME = 4
    SESSION_CLOSED = 5
    OTHER = 6
