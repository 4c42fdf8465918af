"""Shared-secret authentication: a challenge, an HMAC response, never the secret itself."""

from __future__ import annotations

from pathlib import Path

import pytest

from drivers.socket import SocketDriver
from drivers.socket.auth import TOKEN_ENV, load_token, response_for, verify
from drivers.socket.messages import Challenge, Err, Welcome
from drivers.types import Command
from hil_bench.errors import ConfigError
from tests.drivers.socket.conftest import RawClient, running_server

TOKEN = b"a-long-enough-shared-secret"


@pytest.fixture
def secured() -> object:
    with running_server(server_options={"auth_token": TOKEN}) as server:
        yield server


def _raw(server: object) -> RawClient:
    host, port = server.address  # type: ignore[attr-defined]
    return RawClient((host, port))


def test_the_right_response_opens_the_session(secured: object) -> None:
    client = _raw(secured)
    challenge = client.request("HELLO 1 0.0 hilbench/1 lockstep 0.02")
    assert isinstance(challenge, Challenge)
    assert challenge.re == 1
    welcome = client.request(f"AUTH 2 0.0 {response_for(TOKEN, challenge.nonce)}")
    assert isinstance(welcome, Welcome)
    assert welcome.re == 2


def test_a_wrong_response_is_refused_counted_and_closed(secured: object) -> None:
    client = _raw(secured)
    challenge = client.request("HELLO 1 0.0 hilbench/1 lockstep 0.02")
    wrong = response_for(b"another-secret-entirely", challenge.nonce)
    refusal = client.request(f"AUTH 2 0.0 {wrong}")
    assert isinstance(refusal, Err)
    assert refusal.code == "auth"
    assert client.message() is None  # closed
    assert secured.stats.auth_refused == 1  # type: ignore[attr-defined]


def test_a_missing_response_never_opens_the_session(secured: object) -> None:
    client = _raw(secured)
    assert isinstance(client.request("HELLO 1 0.0 hilbench/1 lockstep 0.02"), Challenge)
    refused = client.request("ENABLE 2 0.0")  # no AUTH: there is no session
    assert isinstance(refused, Err)
    assert refused.code == "lifecycle"


def test_a_replayed_response_fails_on_a_new_connection(secured: object) -> None:
    first = _raw(secured)
    challenge = first.request("HELLO 1 0.0 hilbench/1 lockstep 0.02")
    captured = response_for(TOKEN, challenge.nonce)
    assert isinstance(first.request(f"AUTH 2 0.0 {captured}"), Welcome)
    first.request("BYE 3 0.0")
    second = _raw(secured)
    other = second.request("HELLO 1 0.0 hilbench/1 lockstep 0.02")
    assert isinstance(other, Challenge)
    assert other.nonce != challenge.nonce
    replay = second.request(f"AUTH 2 0.0 {captured}")
    assert isinstance(replay, Err)
    assert replay.code == "auth"


def test_the_socket_driver_authenticates_with_its_token(
    secured: object, monkeypatch: pytest.MonkeyPatch
) -> None:
    host, port = secured.address  # type: ignore[attr-defined]
    with SocketDriver(host, port, auth_token=TOKEN) as driver:
        driver.write(Command(0, (1.0, 0.0, 0.0), 0.0))
        driver.advance(0.02)
        assert driver.read().robot_state is not None
    monkeypatch.delenv(TOKEN_ENV, raising=False)
    with pytest.raises(ConfigError, match="requires authentication"):
        SocketDriver(host, port).configure()
    with pytest.raises(ConfigError, match="wrong AUTH response"):
        SocketDriver(host, port, auth_token=b"0123456789abcdef-wrong").configure()


def test_the_token_comes_from_a_file_or_the_environment(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "token").write_bytes(TOKEN + b"\n")
    assert load_token(tmp_path / "token") == TOKEN
    monkeypatch.setenv(TOKEN_ENV, TOKEN.decode())
    assert load_token(None) == TOKEN
    monkeypatch.setenv(TOKEN_ENV, "short")
    with pytest.raises(ConfigError, match="shorter than 16 bytes"):
        load_token(None)
    with pytest.raises(ConfigError, match="cannot read the auth token file"):
        load_token(tmp_path / "missing")
    assert verify(TOKEN, "00" * 16, response_for(TOKEN, "00" * 16))
