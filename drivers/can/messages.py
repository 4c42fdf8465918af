"""The frames of ``hilbench.dbc`` as frozen dataclasses, in physical units.

Each class names its DBC message (``DBC_NAME``) and maps its fields to the
DBC's signals (``SIGNALS``: ``(field, signal)`` pairs); :mod:`drivers.can.codec`
turns them into ``can.Message`` objects and back with cantools. Field types are
``int``, ``float``, ``bool`` or one of the ``IntEnum`` code tables of
:mod:`drivers.can.codes` (the DBC's ``VAL_`` tables); units are in the field
names (``_mm_s``, ``_mm``, ``_px``, ``_us``, ``_ms``). The CAN IDs, scalings
and ranges live only in the DBC, never here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from .codes import ErrorCode, HelloMode, NodeMode, StopReason

__all__ = [
    "E2E_MESSAGES",
    "Alter",
    "CanMessage",
    "Enable",
    "ErrorCode",
    "ErrorFrame",
    "Heartbeat",
    "Hello",
    "HelloAck",
    "HelloMode",
    "NodeMode",
    "NodeStatus",
    "StateApplied",
    "StateHandPx",
    "StatePose",
    "StateStatus",
    "StateTargetPx",
    "Step",
    "Stop",
    "StopReason",
    "VelocityCommand",
]


class _Frame:
    """What every frame class declares (see the module docstring)."""

    __slots__ = ()
    DBC_NAME: ClassVar[str]
    SIGNALS: ClassVar[tuple[tuple[str, str], ...]]


@dataclass(frozen=True, slots=True)
class Stop(_Frame):
    """STOP: a category-2 stop from any node (``client_id`` 0 = not a controller)."""

    DBC_NAME: ClassVar[str] = "STOP"
    SIGNALS: ClassVar[tuple[tuple[str, str], ...]] = (
        ("client_id", "Stop_ClientId"),
        ("reason", "Stop_Reason"),
    )
    client_id: int
    reason: int = 0


@dataclass(frozen=True, slots=True)
class Enable(_Frame):
    """ENABLE: enable (``on``) or disable motion; E2E-protected (``crc`` is filled in by
    :func:`~drivers.can.codec.encode`)."""

    DBC_NAME: ClassVar[str] = "ENABLE"
    SIGNALS: ClassVar[tuple[tuple[str, str], ...]] = (
        ("client_id", "Enable_ClientId"),
        ("on", "Enable_Request"),
        ("counter", "Enable_Counter"),
        ("crc", "Enable_Crc"),
    )
    client_id: int
    on: bool
    counter: int = 0
    crc: int = 0


@dataclass(frozen=True, slots=True)
class ErrorFrame(_Frame):
    """ERROR: the node refused a frame (``ref_id`` its CAN ID, ``ref_seq`` its seq or 65535)."""

    DBC_NAME: ClassVar[str] = "ERROR"
    SIGNALS: ClassVar[tuple[tuple[str, str], ...]] = (
        ("client_id", "Error_ClientId"),
        ("code", "Error_Code"),
        ("ref_id", "Error_RefId"),
        ("ref_seq", "Error_RefSeq"),
        ("count", "Error_Count"),
    )
    client_id: int
    code: ErrorCode
    ref_id: int
    ref_seq: int = 65535
    count: int = 0


@dataclass(frozen=True, slots=True)
class VelocityCommand(_Frame):
    """COMMAND: hand velocity set-point, mm/s, base frame; ``seq`` modulo 1024; E2E-protected."""

    DBC_NAME: ClassVar[str] = "COMMAND"
    SIGNALS: ClassVar[tuple[tuple[str, str], ...]] = (
        ("vx_mm_s", "Cmd_Vx"),
        ("vy_mm_s", "Cmd_Vy"),
        ("vz_mm_s", "Cmd_Vz"),
        ("counter", "Cmd_Counter"),
        ("seq", "Cmd_Seq"),
        ("crc", "Cmd_Crc"),
    )
    vx_mm_s: float
    vy_mm_s: float
    vz_mm_s: float
    counter: int
    seq: int
    crc: int = 0


@dataclass(frozen=True, slots=True)
class Alter(_Frame):
    """ALTER: displacement for the next servo cycle, mm, base frame; ``seq`` modulo 1024;
    E2E-protected."""

    DBC_NAME: ClassVar[str] = "ALTER"
    SIGNALS: ClassVar[tuple[tuple[str, str], ...]] = (
        ("dx_mm", "Alter_Dx"),
        ("dy_mm", "Alter_Dy"),
        ("dz_mm", "Alter_Dz"),
        ("counter", "Alter_Counter"),
        ("seq", "Alter_Seq"),
        ("crc", "Alter_Crc"),
    )
    dx_mm: float
    dy_mm: float
    dz_mm: float
    counter: int
    seq: int
    crc: int = 0


@dataclass(frozen=True, slots=True)
class Step(_Frame):
    """STEP: lockstep, advance one period; ``seq`` modulo 256 is echoed in the state;
    E2E-protected."""

    DBC_NAME: ClassVar[str] = "STEP"
    SIGNALS: ClassVar[tuple[tuple[str, str], ...]] = (
        ("client_id", "Step_ClientId"),
        ("seq", "Step_Seq"),
        ("counter", "Step_Counter"),
        ("crc", "Step_Crc"),
    )
    client_id: int
    seq: int
    counter: int = 0
    crc: int = 0


@dataclass(frozen=True, slots=True)
class StateStatus(_Frame):
    """STATE_STATUS (1/5): status bits, stop reason, plant time modulo 2^32 us."""

    DBC_NAME: ClassVar[str] = "STATE_STATUS"
    SIGNALS: ClassVar[tuple[tuple[str, str], ...]] = (
        ("powered", "Status_Powered"),
        ("enabled", "Status_Enabled"),
        ("watchdog_stop", "Status_WatchdogStop"),
        ("limit_active", "Status_LimitActive"),
        ("fault", "Status_Fault"),
        ("hand_visible", "Status_HandVisible"),
        ("target_visible", "Status_TargetVisible"),
        ("stop_reason", "Status_StopReason"),
        ("counter", "Status_Counter"),
        ("plant_time_us", "Status_PlantTimeUs"),
        ("report", "Status_Report"),
        ("step", "Status_Step"),
    )
    powered: bool
    enabled: bool
    watchdog_stop: bool
    limit_active: bool
    fault: bool
    hand_visible: bool
    target_visible: bool
    stop_reason: StopReason
    counter: int
    plant_time_us: int
    report: int
    step: int


@dataclass(frozen=True, slots=True)
class StateApplied(_Frame):
    """STATE_APPLIED (2/5): last applied command seq (mod 1024) and its plant time, us."""

    DBC_NAME: ClassVar[str] = "STATE_APPLIED"
    SIGNALS: ClassVar[tuple[tuple[str, str], ...]] = (
        ("seq", "Applied_Seq"),
        ("valid", "Applied_Valid"),
        ("time_us", "Applied_TimeUs"),
        ("report", "Applied_Report"),
        ("counter", "Applied_Counter"),
    )
    seq: int
    valid: bool
    time_us: int
    report: int
    counter: int


@dataclass(frozen=True, slots=True)
class StatePose(_Frame):
    """STATE_POSE (3/5): hand position in the base frame, mm."""

    DBC_NAME: ClassVar[str] = "STATE_POSE"
    SIGNALS: ClassVar[tuple[tuple[str, str], ...]] = (
        ("x_mm", "Pose_X"),
        ("y_mm", "Pose_Y"),
        ("z_mm", "Pose_Z"),
        ("report", "Pose_Report"),
        ("counter", "Pose_Counter"),
    )
    x_mm: float
    y_mm: float
    z_mm: float
    report: int
    counter: int


@dataclass(frozen=True, slots=True)
class StateHandPx(_Frame):
    """STATE_HAND_PX (4/5): hand marker image position, px, origin at the image centre."""

    DBC_NAME: ClassVar[str] = "STATE_HAND_PX"
    SIGNALS: ClassVar[tuple[tuple[str, str], ...]] = (
        ("u_px", "HandPx_U"),
        ("v_px", "HandPx_V"),
        ("report", "HandPx_Report"),
        ("counter", "HandPx_Counter"),
    )
    u_px: float
    v_px: float
    report: int
    counter: int


@dataclass(frozen=True, slots=True)
class StateTargetPx(_Frame):
    """STATE_TARGET_PX (5/5): target image position, px, origin at the image centre."""

    DBC_NAME: ClassVar[str] = "STATE_TARGET_PX"
    SIGNALS: ClassVar[tuple[tuple[str, str], ...]] = (
        ("u_px", "TargetPx_U"),
        ("v_px", "TargetPx_V"),
        ("report", "TargetPx_Report"),
        ("counter", "TargetPx_Counter"),
    )
    u_px: float
    v_px: float
    report: int
    counter: int


@dataclass(frozen=True, slots=True)
class HelloAck(_Frame):
    """HELLO_ACK: session accepted; the node's servo period (us), command watchdog (ms) and
    the session key of the motion frames' E2E CRC."""

    DBC_NAME: ClassVar[str] = "HELLO_ACK"
    SIGNALS: ClassVar[tuple[tuple[str, str], ...]] = (
        ("client_id", "Ack_ClientId"),
        ("version", "Ack_Version"),
        ("servo_period_us", "Ack_ServoPeriodUs"),
        ("watchdog_ms", "Ack_WatchdogMs"),
        ("lockstep", "Ack_Mode"),
        ("session_key", "Ack_SessionKey"),
    )
    client_id: int
    version: int
    servo_period_us: int
    watchdog_ms: int
    lockstep: bool
    session_key: int


@dataclass(frozen=True, slots=True)
class Hello(_Frame):
    """HELLO: open a session (lockstep with ``period_us``, or real time) or say BYE;
    E2E-protected (an opening HELLO with session key 0, a BYE with the session's)."""

    DBC_NAME: ClassVar[str] = "HELLO"
    SIGNALS: ClassVar[tuple[tuple[str, str], ...]] = (
        ("client_id", "Hello_ClientId"),
        ("version", "Hello_Version"),
        ("mode", "Hello_Mode"),
        ("period_us", "Hello_PeriodUs"),
        ("counter", "Hello_Counter"),
        ("crc", "Hello_Crc"),
    )
    client_id: int
    version: int
    mode: HelloMode
    period_us: int = 0
    counter: int = 0
    crc: int = 0


@dataclass(frozen=True, slots=True)
class Heartbeat(_Frame):
    """CTRL_HEARTBEAT: the controller is alive (every control cycle)."""

    DBC_NAME: ClassVar[str] = "CTRL_HEARTBEAT"
    SIGNALS: ClassVar[tuple[tuple[str, str], ...]] = (
        ("client_id", "Hb_ClientId"),
        ("counter", "Hb_Counter"),
    )
    client_id: int
    counter: int


@dataclass(frozen=True, slots=True)
class NodeStatus(_Frame):
    """NODE_STATUS: the node's heartbeat: holder (0 none), mode, counts (saturating)."""

    DBC_NAME: ClassVar[str] = "NODE_STATUS"
    SIGNALS: ClassVar[tuple[tuple[str, str], ...]] = (
        ("holder", "Node_Holder"),
        ("mode", "Node_Mode"),
        ("enabled", "Node_Enabled"),
        ("heartbeat_lost", "Node_HeartbeatLost"),
        ("stop_reason", "Node_StopReason"),
        ("bad_frames", "Node_BadFrames"),
        ("counter_errors", "Node_CounterErrors"),
        ("refused", "Node_Refused"),
        ("counter", "Node_Counter"),
    )
    holder: int
    mode: NodeMode
    enabled: bool
    heartbeat_lost: bool
    stop_reason: StopReason
    bad_frames: int
    counter_errors: int
    refused: int
    counter: int


CanMessage = (
    Stop
    | Enable
    | ErrorFrame
    | VelocityCommand
    | Alter
    | Step
    | StateStatus
    | StateApplied
    | StatePose
    | StateHandPx
    | StateTargetPx
    | HelloAck
    | Hello
    | Heartbeat
    | NodeStatus
)
"""Any frame of the DBC."""

E2E_MESSAGES: tuple[type[_Frame], ...] = (VelocityCommand, Alter, Step, Enable, Hello)
"""The frames that move the robot or its session, E2E-protected (a ``crc`` and a
``counter`` field; :mod:`drivers.can.e2e`)."""

ALL_MESSAGES: tuple[type[_Frame], ...] = (
    Stop,
    Enable,
    ErrorFrame,
    VelocityCommand,
    Alter,
    Step,
    StateStatus,
    StateApplied,
    StatePose,
    StateHandPx,
    StateTargetPx,
    HelloAck,
    Hello,
    Heartbeat,
    NodeStatus,
)
