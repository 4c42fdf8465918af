"""Socket sessions that can't be squatted: only a valid HELLO holds the robot, silent
connections are closed, a connection storm does not keep a controller out."""

from __future__ import annotations

import socket
import time
from pathlib import Path

import pytest

from drivers.socket import SocketDriver
from drivers.types import Command
from hil_bench.runner import run_scenario
from hil_bench.scenarios import load_scenario
from tests.drivers.socket.conftest import running_server


def _drive_once(host: str, port: int) -> None:
    with SocketDriver(host, port) as driver:  # lockstep by default
        driver.write(Command(0, (1.0, 0.0, 0.0), 0.0))
        driver.advance(0.02)
        assert driver.read().robot_state is not None


@pytest.mark.parametrize("squat", [b"", b"HELLO 1 0.0 hilb"], ids=["idle", "half a line"])
def test_a_connection_without_a_hello_does_not_hold_the_robot(squat: bytes) -> None:
    with running_server() as server:
        host, port = server.address
        squatter = socket.create_connection((host, port))
        squatter.sendall(squat)
        try:
            _drive_once(host, port)  # at once: connecting took nothing
        finally:
            squatter.close()


def test_a_connection_that_never_says_hello_is_closed_after_the_handshake_timeout() -> None:
    with running_server(server_options={"handshake_timeout_s": 0.3}) as server:
        host, port = server.address
        squatter = socket.create_connection((host, port))
        squatter.settimeout(3.0)
        started = time.monotonic()
        assert squatter.recv(100) == b""  # closed by the server
        assert 0.25 < time.monotonic() - started < 2.0
        squatter.close()
    assert server.stats.handshake_timeouts == 1


def test_a_session_silent_after_its_hello_loses_the_robot_after_the_idle_timeout() -> None:
    with running_server(server_options={"idle_timeout_s": 0.3}) as server:
        host, port = server.address
        silent = socket.create_connection((host, port))
        silent.sendall(b"HELLO 1 0.0 hilbench/1 lockstep 0.02\n")
        silent.settimeout(3.0)
        assert silent.recv(4096).startswith(b"WELCOME")  # it holds the robot...
        started = time.monotonic()
        assert silent.recv(4096) == b""  # ...until its idle timeout ends the session
        assert 0.25 < time.monotonic() - started < 2.0
        silent.close()
        assert server.wait_idle(2.0)
        _drive_once(host, port)
    assert server.stats.idle_timeouts == 1


def test_a_storm_of_500_connections_does_not_keep_a_controller_out(tmp_path: Path) -> None:
    with running_server() as server:
        host, port = server.address
        storm = [socket.create_connection((host, port)) for _ in range(500)]
        try:
            scenario, path = load_scenario(
                "paper-static", [f'run.driver="socket://{host}:{port}"', "expect={}"]
            )
            started = time.monotonic()
            result = run_scenario(scenario, tmp_path, base_dir=path.parent, figures=False)
            assert result.reason == "duration"
            assert result.summary.samples - result.summary.probe_samples == 600
            assert time.monotonic() - started < 30.0
        finally:
            for sock in storm:
                sock.close()
    # every squatter beyond the pending bound was evicted or timed out of its handshake
    assert server.stats.evicted + server.stats.handshake_timeouts >= 500 - server.max_pending
