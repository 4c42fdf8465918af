"""The socket plant server is safe by itself: bad lines, busy, silence, dropped links, limits."""

from __future__ import annotations

import math
from collections.abc import Callable

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from drivers.lifecycle import DriverState
from drivers.socket import SocketDriver
from drivers.socket.messages import Ack, Err, State, Welcome
from drivers.socket.protocol import MAX_LINE_BYTES, MessageError, decode
from drivers.socket.server import SocketPlantServer
from drivers.types import Command
from hil_bench.errors import ConfigError, LifecycleError
from hil_bench.scenarios import load_scenario
from hil_bench.types import RobotStatus
from tests.drivers.socket.conftest import SERVO_PERIOD_S, TIMEOUT_S, RawClient, running_server
from tests.helpers import core_for

APPLIED_SEQ = 100
floats = st.floats(allow_nan=True, allow_infinity=True).map(repr)
huge = st.floats(1.0e5, 1e300).map(lambda v: repr(v) if v > 1e5 else "1e6")
verbs = st.sampled_from(["VEL", "ALTER"])

bad_lines = st.one_of(
    st.binary(max_size=120).filter(lambda b: b"\n" not in b),  # garbage
    st.builds(
        lambda v, s: f"{v} 200 0.0 {s} 0 0".encode(),
        verbs,
        st.sampled_from(["nan", "inf", "-inf", "NaN", "1e999", "-1e400"]),
    ),  # NaN/Inf
    st.builds(lambda v, s: f"{v} 201 0.0 0 {s} 0".encode(), verbs, huge),  # out of range
    st.builds(
        lambda v, n: f"{v} 202 0.0 {' '.join(['1'] * n)}".encode(), verbs, st.integers(0, 2)
    ),  # truncated
    st.builds(lambda n: b"VEL 203 0.0 1 2 " + b"3" * n, st.integers(MAX_LINE_BYTES, 3000)),
    st.builds(lambda s: f"VEL {s} 0.0 50 0 0".encode(), st.integers(0, APPLIED_SEQ)),  # stale
    st.builds(lambda v, f: f"{v} 204 {f} 50 0 0".encode(), verbs, floats),  # bad timestamp
    st.builds(
        lambda w: f"{w} 205 0.0 50 0 0".encode(),
        st.text("ABCDEFGHIJKLMNOPQRSTUVWXYZ?", min_size=1, max_size=8),
    ),  # unknown verb
    st.builds(
        lambda s: f"VEL {s} 0.0 50 0 0".encode(),
        st.sampled_from(["-3", "1.5", "x", "2147483648", "", "0x10"]),
    ),  # bad seq
)


def _applies_nothing(line: bytes) -> bool:
    try:
        msg = decode(line)
    except MessageError:
        return True
    return msg.verb not in ("VEL", "ALTER") or msg.seq <= APPLIED_SEQ  # stale: refused too


def test_bad_lines_get_an_err_reply_and_never_move_the_robot(server: SocketPlantServer) -> None:
    client = RawClient(server.address)
    assert isinstance(client.request("HELLO 1 0.0 hilbench/1 lockstep 0.02"), Welcome)
    assert isinstance(client.request("ENABLE 2 0.0"), Ack)
    assert isinstance(client.request(f"VEL {APPLIED_SEQ} 0.0 0 0 0"), Ack)
    before = client.request("STEP 3 0.0")
    assert isinstance(before, State)
    assert before.applied_seq == APPLIED_SEQ
    sent = 0

    @given(bad_lines)
    @settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))
    def one_bad_line(line: bytes) -> None:
        nonlocal sent
        assume(_applies_nothing(line))
        client.send(line + b"\n")
        sent += 1
        reply = client.message()
        if line.rstrip(b"\r") in (b"ENABLE 2 0.0",):
            return
        assert isinstance(reply, Err), (line, reply)
        assert reply.code in server.stats.errors

    one_bad_line()
    after = client.request("STEP 4 0.0")
    assert isinstance(after, State)
    assert after.applied_seq == APPLIED_SEQ  # nothing applied
    assert after.hand_mm == pytest.approx(before.hand_mm, abs=1e-6)  # nothing moved
    assert after.status & RobotStatus.ENABLED  # and the session survived it all
    assert sum(server.stats.errors.values()) >= sent
    client.close()


@pytest.mark.parametrize(
    ("line", "code"),
    [
        ("VEL 5 0.0 1 0 0", "lifecycle"),  # before HELLO
        ("STEP 5 0.0", "lifecycle"),
        ("HELLO 5 0.0 hilbench/2 lockstep 0.02", "version"),
        ("WELCOME 5 0.0 1 hilbench/1 0.016 0.048 1000", "unknown"),
    ],
)
def test_requests_out_of_order_are_refused_with_a_code(
    raw_client: Callable[[], RawClient], line: str, code: str
) -> None:
    reply = raw_client().request(line)
    assert isinstance(reply, Err)
    assert reply.code == code


def test_motion_before_enable_and_step_in_real_time_are_refused(
    raw_client: Callable[[], RawClient],
) -> None:
    client = raw_client()
    assert isinstance(client.request("HELLO 1 0.0 hilbench/1 realtime 0"), Welcome)
    refused = client.request("VEL 1 0.0 10 0 0")
    assert isinstance(refused, Err)
    assert refused.code == "not_enabled"
    assert refused.re == 1
    step = client.request("STEP 2 0.0")
    assert isinstance(step, Err)
    assert step.code == "lifecycle"
    again = client.request("HELLO 3 0.0 hilbench/1 realtime 0")
    assert isinstance(again, Err)
    assert again.code == "lifecycle"


def test_a_second_hello_is_told_busy_and_closed(raw_client: Callable[[], RawClient]) -> None:
    first = raw_client()
    assert isinstance(first.request("HELLO 1 0.0 hilbench/1 lockstep 0.02"), Welcome)
    second = raw_client()  # connecting takes nothing: only a valid HELLO holds the robot
    refusal = second.request("HELLO 1 0.0 hilbench/1 lockstep 0.02")
    assert isinstance(refusal, Err)
    assert refusal.code == "busy"
    assert refusal.re == 1
    assert "held by another controller" in refusal.text
    assert second.message() is None  # closed by the server
    assert isinstance(first.request("STATE? 2 0.0"), State)  # the first keeps the robot


def test_a_silent_controller_is_stopped_by_the_watchdog_and_told_why() -> None:
    with running_server() as server:
        host, port = server.address
        with SocketDriver(host, port, time_mode="realtime") as driver:
            assert driver.welcome is not None
            watchdog_s = driver.welcome.watchdog_s
            assert watchdog_s == pytest.approx(3 * SERVO_PERIOD_S)
            driver.write(Command(1, (200.0, 0.0, 0.0), 0.0))
            applied_at_s = math.nan
            for _ in range(round(1.0 / SERVO_PERIOD_S)):  # then silence: reads only
                obs = driver.read()
                state = obs.robot_state
                assert state is not None
                if state.last_applied_seq == 1 and math.isnan(applied_at_s):
                    applied_at_s = state.last_applied_stamp_s
                if state.status & RobotStatus.WATCHDOG_STOP:
                    break
            else:
                pytest.fail("the watchdog never tripped")
            stopped_after_s = obs.stamp_s - applied_at_s
            assert stopped_after_s <= watchdog_s + 2 * SERVO_PERIOD_S + 1e-9
            assert not state.status & RobotStatus.ENABLED
            assert driver.last_state is not None
            assert driver.last_state.reason.startswith("watchdog")
            # category 2: ramped to zero with the power on, then still
            for _ in range(10):
                obs = driver.read()
            assert obs.truth is not None
            assert obs.truth.applied_velocity_mm_s == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)
            assert obs.robot_state is not None
            assert obs.robot_state.status & RobotStatus.POWERED
            with pytest.raises(LifecycleError, match="not enabled"):  # until re-enabled
                driver.write(Command(2, (10.0, 0.0, 0.0), 0.0))
            assert driver.state is DriverState.ERROR  # the plant stopped following
            driver.deactivate()  # the recovery: DISABLE, then ENABLE clears the stop
            driver.activate()
            driver.write(Command(3, (10.0, 0.0, 0.0), 0.0))
            assert driver.state is DriverState.ACTIVE


def test_a_dropped_link_stops_the_robot_and_frees_it(server: SocketPlantServer) -> None:
    client = RawClient(server.address)
    assert isinstance(client.request("HELLO 1 0.0 hilbench/1 realtime 0"), Welcome)
    assert isinstance(client.request("ENABLE 2 0.0"), Ack)
    assert isinstance(client.request("VEL 3 0.0 100 0 0"), Ack)
    with server.core.lock:
        session = server.core.realtime_session
    assert session is not None
    client.send(b"VEL 4 0.0 10")  # half a line, then the link goes
    client.close()
    assert server.wait_idle(TIMEOUT_S)
    assert not session.enabled
    assert session.stop_reason == "the controller closed its session"
    assert server.core.holder is None
    assert server.stats.dropped_links == 1
    assert server.stats.errors.get("truncated") == 1


def test_ten_times_the_speed_limit_moves_the_hand_at_the_limit(server: SocketPlantServer) -> None:
    host, port = server.address
    period_s = 0.02
    with SocketDriver(host, port, period_s=period_s) as driver:
        limit_mm_s = driver.welcome.max_speed_mm_s  # type: ignore[union-attr]
        positions, statuses, applied = [], [], []
        for seq in range(8):  # ramp (acceleration limit), then cruise; a command every period
            driver.write(Command(seq, (0.0, 10 * limit_mm_s, 0.0), 0.0))
            driver.advance(period_s)
            obs = driver.read()
            assert obs.robot_state is not None
            assert obs.truth is not None
            positions.append(obs.robot_state.hand_mm[1])
            statuses.append(obs.robot_state.status)
            applied.append(math.hypot(*obs.truth.applied_velocity_mm_s))
    # the set-point is clamped to the limit; the plant's resolved-rate motion realises it
    # within about 1 % (1011 mm/s measured for a 1000 mm/s limit)
    assert max(applied) == pytest.approx(limit_mm_s, rel=0.02)
    assert applied[-1] == pytest.approx(limit_mm_s, rel=0.02)
    assert (positions[-1] - positions[-2]) / period_s == pytest.approx(limit_mm_s, rel=0.02)
    assert all(s & RobotStatus.LIMIT_ACTIVE for s in statuses)


def test_listening_beyond_loopback_needs_allow_remote_and_a_secret_and_warns() -> None:
    scenario, _ = load_scenario("paper-static")
    core = core_for(scenario)
    with pytest.raises(ConfigError, match="allow-remote"):
        SocketPlantServer(core, host="0.0.0.0", announce=lambda _: None)
    with pytest.raises(ConfigError, match="without authentication"):
        SocketPlantServer(core, host="0.0.0.0", allow_remote=True, announce=lambda _: None)
    lines: list[str] = []
    server = SocketPlantServer(
        core,
        host="0.0.0.0",
        allow_remote=True,
        announce=lines.append,
        auth_token=b"0123456789abcdef",
    )
    server._listener.close()
    assert any("WARNING" in line for line in lines)


@pytest.mark.parametrize("port", [-1, 65536, 70000])
def test_a_port_outside_the_range_is_a_one_line_config_error(port: int) -> None:
    from drivers.tcp import listen_tcp
    from hil_bench.errors import ConfigError

    with pytest.raises(ConfigError, match=f"port {port} for the controller: must be 1..65535"):
        listen_tcp("127.0.0.1", port, 4, 0.1, "controller")


def test_an_unknown_verb_is_answered_with_its_readable_seq(
    raw_client: Callable[[], RawClient],
) -> None:
    client = raw_client()
    reply = client.request("JUMP 7 0.0 1 2 3")
    assert isinstance(reply, Err)
    assert reply.code == "unknown"
    assert reply.re == 7  # a client that matches replies by re gets its answer


def test_server_messages_are_numbered_in_the_order_they_are_sent(
    raw_client: Callable[[], RawClient],
) -> None:
    client = raw_client()
    seqs = []
    hello = client.request("HELLO 1 0.0 hilbench/1 realtime 0")  # pushes STATEs as well
    seqs.append(hello.seq)
    for k in range(2, 30):
        seqs.append(client.request(f"STATE? {k} 0.0").seq)
    assert seqs == sorted(seqs)
    assert seqs[0] == 0


def test_a_servo_thread_that_dies_ends_the_server_with_one_line_and_the_robot_stopped() -> None:
    import threading

    from hil_bench.errors import LinkError

    scenario, path = load_scenario("paper-static", [])
    core = core_for(scenario, path.parent, servo_period_s=SERVO_PERIOD_S)
    server = SocketPlantServer(core, announce=lambda _: None)

    def broken_cycle() -> None:
        raise RuntimeError("plant exploded")

    server.servo.cycle = broken_cycle  # type: ignore[method-assign,assignment]
    stop = threading.Event()
    timer = threading.Timer(TIMEOUT_S, stop.set)  # never needed: the server ends first
    timer.start()
    try:
        with pytest.raises(LinkError, match="the servo loop failed: RuntimeError: plant exploded"):
            server.serve(stop)
    finally:
        timer.cancel()
    assert not stop.is_set()
    assert core.realtime_session is None  # closed: no session left to move the robot
