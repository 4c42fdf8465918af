"""The plant node's rules, frame by frame, with no bus and no threads (a fake clock)."""

from __future__ import annotations

from typing import Any, TypeVar

import can
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.can.codec import (
    RollingCounter,
    consumer_timeout_s,
    database,
    decode,
    encode,
    protocol_version,
    session_timeout_s,
)
from drivers.can.e2e import E2eSession
from drivers.can.messages import (
    Enable,
    ErrorCode,
    ErrorFrame,
    Heartbeat,
    Hello,
    HelloAck,
    HelloMode,
    NodeStatus,
    StatePose,
    StateStatus,
    Step,
    Stop,
    StopReason,
    VelocityCommand,
)
from drivers.can.node import CanPlantNode
from hil_bench.scenarios import load_scenario
from tests.helpers import core_for

PERIOD_S = 0.02
SCENARIO, _ = load_scenario("paper-static", ["plant.noise.clip_px=0", "plant.noise.sigma_px=0"])
DB = database()
V = protocol_version()
_M = TypeVar("_M")


class Harness:
    """A node whose frames go to a list, on a clock the test moves; ``open``, ``enable``,
    ``command``, ``step`` and ``bye`` speak as a controller does (E2E counters and CRC with
    the key from HELLO_ACK)."""

    def __init__(self, **core_kwargs: Any) -> None:
        self.now_s = 100.0
        self.core = core_for(SCENARIO, **core_kwargs)
        self.sent: list[can.Message] = []
        self.node = CanPlantNode(self.core, self.sent.append, clock=lambda: self.now_s)
        self.e2e = E2eSession(1, 0)
        self._counters: dict[type, RollingCounter] = {}
        self._seq = 0
        self._steps = 0

    def send(self, msg: Any, e2e: E2eSession | None = None, epoch: int = 0) -> None:
        self.node.handle(encode(msg, e2e=e2e or self.e2e, epoch=epoch))

    def counter(self, kind: type) -> int:
        return self._counters.setdefault(kind, RollingCounter()).next()

    def out(self, kind: type[_M]) -> list[_M]:
        return [m for m in (decode(f) for f in self.sent) if isinstance(m, kind)]

    def open(self, client_id: int = 1, lockstep: bool = True, enable: bool = True) -> None:
        mode = HelloMode.LOCKSTEP if lockstep else HelloMode.REALTIME
        period_us = round(PERIOD_S * 1e6) if lockstep else 0
        hello = Hello(client_id, V, mode, period_us, counter=self.counter(Hello))
        self.send(hello, E2eSession(client_id, 0))
        acks = [a for a in self.out(HelloAck) if a.client_id == client_id]
        if acks:
            self.e2e = E2eSession(client_id, acks[-1].session_key)
        if enable:
            self.enable(client_id)

    def enable(self, client_id: int = 1, on: bool = True) -> None:
        self.send(Enable(client_id, on, counter=self.counter(Enable)))

    def bye(self, client_id: int = 1) -> None:
        self.send(Hello(client_id, V, HelloMode.BYE, counter=self.counter(Hello)))

    def command(self, v_mm_s: tuple[float, float, float]) -> None:
        self._seq += 1
        command = VelocityCommand(
            *v_mm_s, counter=self.counter(VelocityCommand), seq=self._seq % 1024
        )
        self.send(command, epoch=self._seq // 1024)

    def step(self, client_id: int = 1, heartbeat: bool = True) -> StatePose:
        if heartbeat:
            self.send(Heartbeat(client_id, self._steps % 16))
        self._steps += 1
        step = Step(client_id, self._steps % 256, counter=self.counter(Step))
        self.send(step, epoch=self._steps // 256)
        return self.out(StatePose)[-1]

    def hand_mm(self) -> np.ndarray:
        return np.asarray(self.core.session("can-client-1").plant.hand_position_mm())


def test_hello_is_acknowledged_with_the_first_state_and_a_second_controller_gets_busy() -> None:
    h = Harness()
    h.open(client_id=1)
    ack = h.out(HelloAck)
    assert [a.client_id for a in ack] == [1]
    assert ack[0].lockstep
    assert len(h.out(StateStatus)) == 1
    h.send(Hello(2, V, HelloMode.LOCKSTEP, 20000), E2eSession(2, 0))
    errors = h.out(ErrorFrame)
    assert [(e.client_id, e.code) for e in errors] == [(2, ErrorCode.BUSY)]
    assert h.core.holder == "can-client-1"
    assert h.core.refused_sessions == 1
    h.send(Step(2, 1))  # nor may it step the robot
    assert h.out(ErrorFrame)[-1].code is ErrorCode.NOT_HOLDER
    h.bye(1)
    h.send(Hello(2, V, HelloMode.LOCKSTEP, 20000), E2eSession(2, 0))
    assert h.core.holder == "can-client-2"


def test_a_dead_holder_is_replaced_only_after_the_dbc_session_timeout() -> None:
    h = Harness()
    h.open(client_id=1)
    h.now_s += session_timeout_s() * 0.5
    h.send(Hello(2, V, HelloMode.LOCKSTEP, 20000), E2eSession(2, 0))
    assert h.core.holder == "can-client-1"
    h.now_s += session_timeout_s()
    h.send(Hello(2, V, HelloMode.LOCKSTEP, 20000), E2eSession(2, 0))
    assert h.core.holder == "can-client-2"


def test_lockstep_heartbeat_silence_stops_the_robot_within_the_consumer_timeout() -> None:
    h = Harness()
    h.open()
    limit_steps = round(consumer_timeout_s() / PERIOD_S)
    for _ in range(limit_steps + 2):
        h.command((50.0, 0.0, 0.0))
        h.step(heartbeat=False)
    session = h.core.session("can-client-1")
    assert not session.enabled
    assert "heartbeat lost" in session.stop_reason
    status = h.out(StateStatus)[-1]
    assert status.stop_reason is StopReason.HEARTBEAT
    assert status.watchdog_stop
    assert not status.enabled
    h.command((50.0, 0.0, 0.0))
    assert h.out(ErrorFrame)[-1].code is ErrorCode.NOT_ENABLED  # later commands refused
    before = h.hand_mm()
    for _ in range(3):
        h.step()
    np.testing.assert_allclose(h.hand_mm(), before, atol=1e-6)  # ramped to zero, stays put
    h.enable(1)
    assert h.core.session("can-client-1").enabled
    assert h.out(NodeStatus)[-1].enabled


def test_real_time_heartbeat_silence_stops_the_robot_and_the_status_says_why() -> None:
    h = Harness(servo_period_s=0.016)
    h.open(lockstep=False)
    session = h.core.session("can-client-1")
    h.send(Heartbeat(1, 0))
    h.now_s += consumer_timeout_s() * 0.9
    h.node.tick()
    assert session.enabled
    h.now_s += consumer_timeout_s() * 0.2
    h.node.tick()
    assert not session.enabled
    assert "ConsumerTimeoutMs" in session.stop_reason
    node_status = h.out(NodeStatus)[-1]
    assert node_status.heartbeat_lost
    assert node_status.stop_reason is StopReason.HEARTBEAT
    h.node.publish_state(session.sample())
    assert h.out(StateStatus)[-1].stop_reason is StopReason.HEARTBEAT


def test_a_stop_frame_from_any_node_stops_the_robot_until_it_is_reenabled() -> None:
    h = Harness()
    h.open()
    h.command((30.0, 0.0, 0.0))
    h.step()
    h.send(Stop(0, 0))
    assert not h.core.session("can-client-1").enabled
    h.step()
    assert h.out(StateStatus)[-1].stop_reason is StopReason.STOP_FRAME
    h.command((30.0, 0.0, 0.0))
    assert h.out(ErrorFrame)[-1].code is ErrorCode.NOT_ENABLED


def test_four_times_the_velocity_limit_moves_the_hand_at_the_limit() -> None:
    h = Harness()
    h.open()
    session = h.core.session("can-client-1")
    limit_mm_s = session.max_speed_mm_s
    assert (
        4.0 * limit_mm_s <= DB.get_message_by_name("COMMAND").get_signal_by_name("Cmd_Vx").maximum
    )
    poses = []
    for _ in range(12):
        h.command((4.0 * limit_mm_s, 0.0, 0.0))
        pose = h.step()
        poses.append((pose.x_mm, pose.y_mm, pose.z_mm))
    speed_mm_s = np.linalg.norm(np.diff(poses, axis=0)[-4:], axis=1) / PERIOD_S
    # measured over the bus; 2 %: the plant's resolved-rate step and Pose's 0.05 mm resolution
    np.testing.assert_allclose(speed_mm_s, limit_mm_s, rtol=0.02)
    assert h.out(StateStatus)[-1].limit_active


def test_heartbeat_counter_skips_are_counted_but_the_heartbeat_still_counts() -> None:
    h = Harness()
    h.open()
    h.send(Heartbeat(1, 0))
    h.send(Heartbeat(1, 5))
    assert h.node.counters.errors == 1
    assert not h.node.heartbeat_lost


# -- malformed frames ------------------------------------------------------------------------
_NODE_BOUND = [
    DB.get_message_by_name(n)
    for n in ("STOP", "ENABLE", "COMMAND", "ALTER", "STEP", "HELLO", "CTRL_HEARTBEAT")
]


@st.composite
def malformed_frame(draw: st.DrawFn) -> can.Message:
    spec = draw(st.sampled_from(_NODE_BOUND))
    kind = draw(st.sampled_from(["length", "range", "extended", "remote"]))
    if kind == "length":
        size = draw(st.integers(0, 8).filter(lambda n: n != spec.length))
        return can.Message(
            arbitration_id=spec.frame_id,
            data=draw(st.binary(min_size=size, max_size=size)),
            is_extended_id=False,
        )
    if kind in ("extended", "remote"):
        return can.Message(
            arbitration_id=spec.frame_id,
            is_extended_id=kind == "extended",
            is_remote_frame=kind == "remote",
            dlc=spec.length,
            data=None if kind == "remote" else bytes(spec.length),
        )
    spec = draw(
        st.sampled_from([DB.get_message_by_name("COMMAND"), DB.get_message_by_name("ALTER")])
    )
    values: dict[str, float] = {s.name: 0 for s in spec.signals}
    signal = draw(st.sampled_from([s for s in spec.signals if s.is_signed]))
    top = (2 ** (signal.length - 1) - 1) * signal.scale
    bound = float(signal.maximum)
    magnitude = draw(st.floats(bound + signal.scale, top))
    values[signal.name] = draw(st.sampled_from([1.0, -1.0])) * magnitude
    data = spec.encode(values, strict=False)
    return can.Message(arbitration_id=spec.frame_id, data=data, is_extended_id=False)


def test_malformed_or_out_of_range_frames_get_errors_and_never_move_the_robot() -> None:
    h = Harness()
    h.open()
    start = h.hand_mm()

    @settings(max_examples=150, deadline=None)
    @given(st.lists(malformed_frame(), min_size=1, max_size=6))
    def prop(frames: list[can.Message]) -> None:
        h.enable(1)  # keeps the command watchdog from disabling the robot
        bad_before, errors_before = h.node.bad_frames, len(h.out(ErrorFrame))
        for frame in frames:
            h.node.handle(frame)
        assert h.node.bad_frames == bad_before + len(frames)
        assert len(h.out(ErrorFrame)) == errors_before + len(frames)
        h.step()
        state = h.core.session("can-client-1").sample()
        assert state.last_applied_seq == -1
        np.testing.assert_allclose(h.hand_mm(), start, atol=1e-6)

    prop()


def test_random_frames_never_crash_the_node() -> None:
    h = Harness()
    h.open()

    @settings(max_examples=400, deadline=None)
    @given(
        st.sampled_from([m.frame_id for m in DB.messages]) | st.integers(0, 0x7FF),
        st.binary(max_size=8),
    )
    def prop(fid: int, data: bytes) -> None:
        h.node.handle(can.Message(arbitration_id=fid, data=data, is_extended_id=False))

    prop()


def test_a_hello_spoofing_a_live_holders_id_is_refused_and_resets_nothing() -> None:
    h = Harness()
    h.open(client_id=1)
    h.command((40.0, 0.0, 0.0))
    for _ in range(5):
        h.step()
    before = h.hand_mm()
    h.send(Hello(1, V, HelloMode.LOCKSTEP, 20000), E2eSession(1, 0))  # under the holder's id
    assert h.out(ErrorFrame)[-1].code is ErrorCode.BUSY
    np.testing.assert_allclose(h.hand_mm(), before)  # the plant was not reset
    assert h.core.holder == "can-client-1"


def test_a_command_whose_seq_jumps_far_ahead_is_refused_and_never_moves_the_robot() -> None:
    h = Harness()
    h.open(client_id=1)
    h.command((0.0, 0.0, 0.0))
    h.step()
    before = h.hand_mm()
    # a second node injects a fast command with seq + 500 (1000 would unwrap as stale)
    # (it knows the scheme: the CRC and the counter are right, only the seq gives it away)
    h.send(VelocityCommand(800.0, 0.0, 0.0, counter=1, seq=(h._seq + 500) % 1024))
    assert h.out(ErrorFrame)[-1].code is ErrorCode.SEQ_JUMP
    for _ in range(5):  # the real controller goes on holding still
        h.command((0.0, 0.0, 0.0))
        h.step()
    np.testing.assert_allclose(h.hand_mm(), before, atol=1e-6)  # never applied
    h.command((10.0, 0.0, 0.0))  # the real controller's next command still applies
    h.step()
    assert h.hand_mm()[0] > before[0]


# -- end-to-end protection -------------------------------------------------------------------
def test_a_command_with_another_sessions_crc_is_refused_and_never_moves_the_robot() -> None:
    h = Harness()
    h.open(client_id=1)
    h.command((0.0, 0.0, 0.0))
    h.step()
    before = h.hand_mm()
    key = h.e2e.key
    for wrong in (E2eSession(1, key ^ 0x01), E2eSession(2, key), E2eSession(1, 0)):
        forged = VelocityCommand(800.0, 0.0, 0.0, counter=h._seq % 16 + 1, seq=h._seq + 1)
        h.send(forged, wrong)  # a previous session's key, another client's, no key
        error = h.out(ErrorFrame)[-1]
        assert (error.client_id, error.code, error.ref_seq) == (1, ErrorCode.BAD_CRC, h._seq + 1)
    h.step()
    np.testing.assert_allclose(h.hand_mm(), before, atol=1e-6)
    h.command((10.0, 0.0, 0.0))  # the holder's stream is undisturbed
    h.step()
    assert h.hand_mm()[0] > before[0]
    assert h.node.bad_frames == 3


def test_a_repeated_or_far_jumped_counter_is_refused_and_the_holders_next_frame_applies() -> None:
    h = Harness()
    h.open(client_id=1)
    h.command((0.0, 0.0, 0.0))  # counter 0, seq 1
    h.step()
    before = h.hand_mm()
    for counter in (0, 3, 9):  # repeated (a replay), three ahead, far off
        h.send(VelocityCommand(800.0, 0.0, 0.0, counter=counter, seq=2))
        assert h.out(ErrorFrame)[-1].code is ErrorCode.BAD_COUNTER
    h.step()
    np.testing.assert_allclose(h.hand_mm(), before, atol=1e-6)
    h.command((10.0, 0.0, 0.0))  # counter 1: the reference did not move
    h.step()
    assert h.core.session("can-client-1").sample().last_applied_seq == 2


def test_forged_step_enable_and_bye_frames_are_refused_and_the_session_stands() -> None:
    h = Harness()
    h.open(client_id=1)
    wrong = E2eSession(1, h.e2e.key ^ 0x80)
    steps_before = len(h.out(StatePose))
    h.send(Step(1, 99, counter=1), wrong)
    assert h.out(ErrorFrame)[-1].code is ErrorCode.BAD_CRC
    assert len(h.out(StatePose)) == steps_before  # no step was taken
    h.send(Enable(1, False, counter=1), wrong)
    assert h.out(ErrorFrame)[-1].code is ErrorCode.BAD_CRC
    assert h.core.session("can-client-1").enabled
    h.send(Hello(1, V, HelloMode.BYE, counter=1), E2eSession(1, 0))  # a spoofed BYE
    assert h.out(ErrorFrame)[-1].code is ErrorCode.BAD_CRC
    assert h.core.holder == "can-client-1"
    h.bye(1)  # the holder's own BYE closes it
    assert h.core.holder is None


def test_each_session_draws_a_new_key_and_the_old_sessions_frames_fail() -> None:
    h = Harness()
    h.node = CanPlantNode(
        h.core, h.sent.append, clock=lambda: h.now_s, draw_key=iter([17, 42]).__next__
    )
    h.open(client_id=1)
    old = h.e2e
    assert old.key == 17
    h.bye(1)
    h.open(client_id=1)  # the same controller, restarted
    assert h.e2e.key == 42
    h.send(VelocityCommand(50.0, 0.0, 0.0, counter=0, seq=1), old)
    assert h.out(ErrorFrame)[-1].code is ErrorCode.BAD_CRC


def test_a_hello_of_another_protocol_version_is_refused() -> None:
    h = Harness()
    h.send(Hello(1, V - 1, HelloMode.LOCKSTEP, 20000), E2eSession(1, 0))
    assert h.out(ErrorFrame)[-1].code is ErrorCode.BAD_CONFIG
    assert h.core.holder is None


def test_a_command_replayed_a_seq_wrap_later_fails_the_crc_and_is_never_applied() -> None:
    h = Harness()
    h.open(client_id=1)
    h.command((300.0, 0.0, 0.0))  # command 1: recorded by a node on the bus
    recorded = encode(VelocityCommand(300.0, 0.0, 0.0, counter=0, seq=1), e2e=h.e2e, epoch=0)
    for _ in range(1022):  # 1022 commands later its seq and counter fit again
        h.command((0.0, 0.0, 0.0))
    before = h.hand_mm()
    h.node.handle(recorded)
    assert h.out(ErrorFrame)[-1].code is ErrorCode.BAD_CRC  # the epoch told them apart
    h.step()
    session = h.core.session("can-client-1")
    assert session.sample().last_applied_seq == 1023  # the holder's last, not the replay
    np.testing.assert_allclose(h.hand_mm(), before, atol=1e-6)
    h.command((0.0, 0.0, 0.0))  # the holder's stream goes on
    h.step()
    assert session.sample().last_applied_seq == 1024


def test_a_stale_replay_is_refused_without_throwing_the_holders_counter_off() -> None:
    h = Harness()
    h.open(client_id=1)
    frames = []
    for _ in range(16):
        h.command((0.0, 0.0, 0.0))
        frames.append(
            h.sent
            and encode(
                VelocityCommand(0.0, 0.0, 0.0, counter=(h._seq - 1) % 16, seq=h._seq), e2e=h.e2e
            )
        )
    h.node.handle(frames[0])  # from 15 commands ago: its counter fits, its seq is stale
    assert h.out(ErrorFrame)[-1].code is ErrorCode.STALE_SEQ
    errors = len(h.out(ErrorFrame))
    h.command((10.0, 0.0, 0.0))  # the holder's next frame is still taken
    h.step()
    assert len(h.out(ErrorFrame)) == errors
    assert h.core.session("can-client-1").sample().last_applied_seq == 17


def test_a_replayed_step_does_not_step_the_plant() -> None:
    h = Harness()
    h.open(client_id=1)
    for _ in range(17):
        h.command((0.0, 0.0, 0.0))
        h.step()
    states = len(h.out(StatePose))
    old_step = encode(Step(1, 2, counter=1), e2e=h.e2e)  # STEP 2, counter 1: 16 ago
    h.node.handle(old_step)
    assert h.out(ErrorFrame)[-1].code is ErrorCode.STALE_SEQ
    assert len(h.out(StatePose)) == states


def test_a_new_session_key_never_repeats_the_previous_one_or_is_zero() -> None:
    h = Harness()
    draws = iter([42, 42, 0, 42, 7])
    h.node = CanPlantNode(
        h.core, h.sent.append, clock=lambda: h.now_s, draw_key=lambda: next(draws)
    )
    h.open(client_id=1)
    assert h.e2e.key == 42
    h.bye(1)
    h.open(client_id=1)
    assert h.e2e.key == 7  # 42 again and 0 were drawn and refused
