"""A state report as five STATE frames, and the five frames back as one state.

The node turns each :class:`~hil_bench.server.sample.PlantSample` into
STATE_STATUS, STATE_APPLIED, STATE_POSE, STATE_HAND_PX and STATE_TARGET_PX, all
carrying the same report number (modulo 256) and a rolling counter
(:func:`state_frames`). The controller's :class:`StateAssembler` collects them
by report number, in any order, and hands back a :class:`CanState` when all
five of one report are in; the newest complete report wins, older partial
ones are dropped.

Times cross the bus modulo 2^32 us (71.6 minutes) and command numbers modulo
1024; :func:`unwrap` restores them against a reference close to them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import cast

from hil_bench.server.sample import PlantSample
from hil_bench.types import PixelXY, RobotStatus, Vector3

from .messages import (
    StateApplied,
    StateHandPx,
    StatePose,
    StateStatus,
    StateTargetPx,
    StopReason,
)

__all__ = ["CanState", "StateAssembler", "state_frames", "stop_reason_code", "unwrap"]

TIME_MODULUS_US = 1 << 32
SEQ_MODULUS = 1024
REPORT_MODULUS = 256
_FEATURE_LIMIT_PX = 650.0
_POSE_LIMIT_MM = 1600.0

StateFrame = StateStatus | StateApplied | StatePose | StateHandPx | StateTargetPx
_PARTS = (StateStatus, StateApplied, StatePose, StateHandPx, StateTargetPx)


def unwrap(raw: int, reference: int, modulus: int) -> int:
    """The integer congruent to ``raw`` modulo ``modulus`` nearest to ``reference``."""
    delta = (raw - reference) % modulus
    if delta >= modulus // 2:
        delta -= modulus
    return reference + delta


def stop_reason_code(reason: str, heartbeat_lost: bool, stop_frame: bool) -> StopReason:
    """The DBC's stop-reason code for a session's ``stop_reason`` text."""
    if not reason:
        return StopReason.NONE
    if heartbeat_lost:
        return StopReason.HEARTBEAT
    if stop_frame:
        return StopReason.STOP_FRAME
    if reason.startswith("watchdog"):
        return StopReason.WATCHDOG
    if "closed" in reason:
        return StopReason.SESSION_CLOSED
    if "controller" in reason:
        return StopReason.CONTROLLER
    return StopReason.OTHER


def _feature(value: PixelXY | None) -> PixelXY | None:
    if value is None or not all(math.isfinite(v) and abs(v) <= _FEATURE_LIMIT_PX for v in value):
        return None
    return value


def _clip_mm(value: float) -> float:
    return max(-_POSE_LIMIT_MM, min(_POSE_LIMIT_MM, value))


def state_frames(
    state: PlantSample,
    *,
    counter: int,
    step: int,
    stop_reason: StopReason,
    extra_status: RobotStatus = RobotStatus.NONE,
) -> list[StateFrame]:
    """The five STATE frames of one report (``state.seq`` modulo 256 is the report number).

    A feature beyond the DBC's +-650 px is reported not visible; a pose beyond
    +-1600 mm is clipped (the workspace box keeps the hand well inside).
    """
    report = state.seq % REPORT_MODULUS
    status = state.status | extra_status
    hand, target = _feature(state.hand_px), _feature(state.target_px)
    applied = state.last_applied_seq >= 0 and math.isfinite(state.last_applied_time_s)
    applied_us = round(state.last_applied_time_s * 1e6) if applied else 0
    x, y, z = (_clip_mm(v) for v in state.hand_mm)
    return [
        StateStatus(
            powered=bool(status & RobotStatus.POWERED),
            enabled=bool(status & RobotStatus.ENABLED),
            watchdog_stop=bool(status & RobotStatus.WATCHDOG_STOP),
            limit_active=bool(status & RobotStatus.LIMIT_ACTIVE),
            fault=bool(status & RobotStatus.FAULT),
            hand_visible=hand is not None,
            target_visible=target is not None,
            stop_reason=stop_reason,
            counter=counter,
            plant_time_us=round(state.plant_time_s * 1e6) % TIME_MODULUS_US,
            report=report,
            step=step % REPORT_MODULUS,
        ),
        StateApplied(
            seq=state.last_applied_seq % SEQ_MODULUS if applied else 0,
            valid=applied,
            time_us=applied_us % TIME_MODULUS_US,
            report=report,
            counter=counter,
        ),
        StatePose(x_mm=x, y_mm=y, z_mm=z, report=report, counter=counter),
        StateHandPx(
            u_px=hand[0] if hand else 0.0,
            v_px=hand[1] if hand else 0.0,
            report=report,
            counter=counter,
        ),
        StateTargetPx(
            u_px=target[0] if target else 0.0,
            v_px=target[1] if target else 0.0,
            report=report,
            counter=counter,
        ),
    ]


@dataclass(frozen=True, slots=True)
class CanState:
    """One complete state report as the controller sees it.

    Attributes:
        report: report number modulo 256.
        step: lockstep: the STEP number (modulo 256) it answers.
        plant_time_us: plant time of the report modulo 2^32 us.
        status: :class:`RobotStatus` bits.
        stop_reason: why the robot is stopped.
        applied_seq: last applied command number modulo 1024, or None before any.
        applied_time_us: plant time it was first applied, modulo 2^32 us.
        hand_mm: hand position, mm.
        hand_px, target_px: camera features, px; None if not visible.
        applied_arrival_s: when STATE_APPLIED arrived (perf_counter), s.
        arrival_s: when the last of the five frames arrived (perf_counter), s.
    """

    report: int
    step: int
    plant_time_us: int
    status: RobotStatus
    stop_reason: StopReason
    applied_seq: int | None
    applied_time_us: int
    hand_mm: Vector3
    hand_px: PixelXY | None
    target_px: PixelXY | None
    applied_arrival_s: float
    arrival_s: float


def _status_bits(s: StateStatus) -> RobotStatus:
    bits = RobotStatus.NONE
    for flag, on in (
        (RobotStatus.POWERED, s.powered),
        (RobotStatus.ENABLED, s.enabled),
        (RobotStatus.WATCHDOG_STOP, s.watchdog_stop),
        (RobotStatus.LIMIT_ACTIVE, s.limit_active),
        (RobotStatus.FAULT, s.fault),
    ):
        if on:
            bits |= flag
    return bits


class StateAssembler:
    """Collects STATE frames by report number into :class:`CanState` values."""

    def __init__(self) -> None:
        self._parts: dict[int, dict[type, tuple[float, StateFrame]]] = {}
        #: partial reports dropped because a newer report completed first
        self.dropped = 0

    def feed(self, frame: StateFrame, arrival_s: float) -> CanState | None:
        """Add one frame; the completed state if this was the last of its report."""
        parts = self._parts.setdefault(frame.report, {})
        parts[type(frame)] = (arrival_s, frame)
        if len(parts) < len(_PARTS):
            return None
        done = frame.report
        del self._parts[done]
        for report in list(self._parts):  # older partial reports will never complete
            if not 0 < (report - done) % REPORT_MODULUS < REPORT_MODULUS // 2:
                del self._parts[report]
                self.dropped += 1
        return _assemble(parts)


def _assemble(parts: dict[type, tuple[float, StateFrame]]) -> CanState:
    status = cast(StateStatus, parts[StateStatus][1])
    applied_at, applied_frame = parts[StateApplied]
    applied = cast(StateApplied, applied_frame)
    pose = cast(StatePose, parts[StatePose][1])
    hand = cast(StateHandPx, parts[StateHandPx][1])
    target = cast(StateTargetPx, parts[StateTargetPx][1])
    return CanState(
        report=status.report,
        step=status.step,
        plant_time_us=status.plant_time_us,
        status=_status_bits(status),
        stop_reason=status.stop_reason,
        applied_seq=applied.seq if applied.valid else None,
        applied_time_us=applied.time_us,
        hand_mm=(pose.x_mm, pose.y_mm, pose.z_mm),
        hand_px=(hand.u_px, hand.v_px) if status.hand_visible else None,
        target_px=(target.u_px, target.v_px) if status.target_visible else None,
        applied_arrival_s=applied_at,
        arrival_s=max(t for t, _ in parts.values()),
    )
