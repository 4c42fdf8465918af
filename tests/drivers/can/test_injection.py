"""A second node on the bus injecting frames during a lockstep run over CAN.

The attacker snoops the bus (the session key in HELLO_ACK, the controller's
counters and sequence numbers) and, between the controller's COMMAND and STEP
of each tick, sends one forged frame. Every one is refused with an ERROR frame,
the controller counts them as not its own, and the hand moves exactly as in the
same run without an attacker. A replay of the controller's own frame is the one
the controller cannot tell from a refusal of its own: its run stops, naming it.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import can
import pytest

from drivers.can import CanDriver
from drivers.can.codec import decode, encode, frame_id, protocol_version
from drivers.can.e2e import E2eSession
from drivers.can.messages import (
    Enable,
    Hello,
    HelloAck,
    HelloMode,
    Step,
    VelocityCommand,
)
from drivers.types import Command
from hil_bench.errors import ProtocolError
from hil_bench.types import Vector3

from .conftest import virtual_node

TICKS = 48
PERIOD_S = 0.02
CLIENT = 6


class Attacker:
    """A node on the same virtual channel that reads everything and forges frames."""

    def __init__(self, channel: str) -> None:
        self.bus = can.Bus(interface="virtual", channel=channel, receive_own_messages=False)
        self.key: int | None = None
        self.last_cmd: VelocityCommand | None = None
        self.last_cmd_frame: can.Message | None = None
        self.sent = 0

    def snoop(self) -> None:
        while (frame := self.bus.recv(0.0)) is not None:
            try:
                msg = decode(frame)
            except ProtocolError:
                continue
            if isinstance(msg, HelloAck) and msg.client_id == CLIENT:
                self.key = msg.session_key
            elif isinstance(msg, VelocityCommand):
                self.last_cmd, self.last_cmd_frame = msg, frame

    def send(self, msg: object, e2e: E2eSession) -> None:
        self.bus.send(encode(msg, e2e=e2e))  # type: ignore[arg-type]
        self.sent += 1

    def forge(self, tick: int) -> None:
        """One forged frame, of a kind that depends on ``tick``."""
        self.snoop()
        assert self.key is not None
        assert self.last_cmd is not None
        right = E2eSession(CLIENT, self.key)
        c, s = self.last_cmd.counter, self.last_cmd.seq
        fast = (900.0, -900.0, 0.0)
        kind = tick % 7
        if kind == 0:  # a node that does not know the scheme: a raw frame
            data = bytes([0x5A, (c + 1) % 16 | 0xF0, 0x11, 0x22, 0x33, 0x44, 0x55, 0x66])
            self.bus.send(
                can.Message(
                    arbitration_id=frame_id(VelocityCommand), data=data, is_extended_id=False
                )
            )
            self.sent += 1
        elif kind == 1:  # CRC-broken: right counter and seq, wrong key
            wrong = E2eSession(CLIENT, self.key ^ 0x3C)
            self.send(VelocityCommand(*fast, counter=(c + 1) % 16, seq=(s + 1) % 1024), wrong)
        elif kind == 2:  # counter-broken: right key, the counter repeated
            self.send(VelocityCommand(*fast, counter=c, seq=(s + 1) % 1024), right)
        elif kind == 3:  # seq jump: right key and counter, seq far ahead
            self.send(VelocityCommand(*fast, counter=(c + 1) % 16, seq=(s + 300) % 1024), right)
        elif kind == 4:  # a forged STEP under the holder's id
            self.send(Step(CLIENT, 200, counter=15), E2eSession(CLIENT, self.key ^ 1))
        elif kind == 5:  # a forged DISABLE
            self.send(Enable(CLIENT, False, counter=7), E2eSession(CLIENT, 0))
        else:  # a spoofed BYE, then nothing else this tick
            self.send(
                Hello(CLIENT, protocol_version(), HelloMode.BYE, counter=1), E2eSession(CLIENT, 0)
            )

    def close(self) -> None:
        self.bus.shutdown()


def _velocity(tick: int) -> Vector3:
    return (40.0 - tick, 25.0 if tick % 10 < 5 else -25.0, 0.0)


@contextmanager
def _driver(channel: str) -> Iterator[CanDriver]:
    with CanDriver("virtual", channel, client_id=CLIENT, period_s=PERIOD_S) as d:
        yield d


def _run(attack: bool) -> tuple[list[Vector3], CanDriver, int]:
    """The hand positions of a fixed command pattern, with or without the attacker."""
    hands: list[Vector3] = []
    with virtual_node() as node:
        attacker = Attacker(node.channel)
        try:
            with _driver(node.channel) as d:
                d.read()
                for tick in range(TICKS):
                    d.write(Command(tick, _velocity(tick), tick * PERIOD_S))
                    if attack:
                        attacker.forge(tick)
                    d.advance(PERIOD_S)
                    state = d.read().robot_state
                    assert state is not None
                    hands.append(state.hand_mm)
                return hands, d, attacker.sent
        finally:
            attacker.close()


def test_injected_crc_broken_counter_broken_and_seq_jump_frames_never_move_the_robot() -> None:
    clean, _, _ = _run(attack=False)
    attacked, driver, forged = _run(attack=True)
    assert forged == TICKS
    assert attacked == clean  # bit for bit: nothing forged was applied, nothing was skipped
    assert driver.other_refusals == forged  # each was refused, and told to the controller
    codes = {e.code.name for e in driver.node_errors}
    assert codes == {"BAD_CRC", "BAD_COUNTER", "SEQ_JUMP"}


def test_a_replay_of_the_controllers_own_command_stops_its_run_naming_it() -> None:
    with virtual_node() as node:
        attacker = Attacker(node.channel)
        try:
            with _driver(node.channel) as d:
                d.read()
                d.write(Command(0, (5.0, 0.0, 0.0), 0.0))
                attacker.snoop()
                assert attacker.last_cmd_frame is not None
                attacker.bus.send(attacker.last_cmd_frame)  # the same bytes again
                with pytest.raises(
                    ProtocolError, match=r"refused this controller's COMMAND seq 0: BAD_COUNTER"
                ):
                    d.advance(PERIOD_S)
        finally:
            attacker.close()


def test_a_forged_frame_naming_the_holders_own_seq_does_not_stop_its_run() -> None:
    with virtual_node() as node:
        attacker = Attacker(node.channel)
        try:
            with _driver(node.channel) as d:
                d.read()
                for tick in range(20):
                    d.write(Command(tick, (5.0, 0.0, 0.0), tick * PERIOD_S))
                    attacker.snoop()
                    assert attacker.last_cmd is not None
                    # no key: the CRC fails, and the node's ERROR names the holder's seq
                    forged = VelocityCommand(
                        900.0, 0.0, 0.0, counter=attacker.last_cmd.counter,
                        seq=attacker.last_cmd.seq,
                    )  # fmt: skip
                    attacker.send(forged, E2eSession(CLIENT, 0))
                    d.advance(PERIOD_S)
                    d.read()
                assert d.other_refusals == 20
                assert {e.code.name for e in d.node_errors} == {"BAD_CRC"}
        finally:
            attacker.close()
