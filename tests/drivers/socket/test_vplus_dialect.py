"""The plant server's V+ dialect (``--robot-dialect vplus``) and the 24-bit seqs on the wire:
float32 numbers, CR LF, lines in fragments, seqs that wrap, requests in one V+ string."""

from __future__ import annotations

import random
import re

import numpy as np
import pytest

from drivers.socket.dialect import Fragmenter, VplusDialect, real
from drivers.socket.messages import Ack, Err, State, StateTruth, Welcome
from drivers.socket.protocol import MAX_SEQ, decode
from hil_bench.cli import main
from hil_bench.errors import ConfigError
from tests.drivers.socket.conftest import RawClient, running_server

_NUMBER = re.compile(rb"-?\d+(?:\.\d+)?")


def _state(applied: int = 16_777_215) -> State:
    return State(
        0, 1234.5678901234, -1, 0.06000000000000001,
        (0.0004030305547075841, -379.99895215034485, 8.3e-14),
        (-0.7839341808668968, -1.778443667705482, 0.10500000000000002), 3, applied, 0.04,
        (0.5762723938729583, 1.3702609581897658), (200.00000000000003, -99.99999999999999), 0.06,
        "", StateTruth((0.1, 0.2), ((0.7126530612244897, -3.5e-23, 2.9e-07), (0.0, 0.83, 8.7e-07)),
                       (12.495275551316354, -3.992021083831787, 4.2e-12)),
    )  # fmt: skip


def test_a_vplus_state_has_float32_numbers_without_exponents_and_ends_in_crlf() -> None:
    line = VplusDialect().encode(_state())
    assert line.endswith(b"\r\n")
    assert re.search(rb"\d[eE]", line) is None  # no exponent anywhere
    numbers = _NUMBER.findall(line.split(b" ", 1)[1])
    assert numbers
    for token in numbers:  # every number is the shortest decimal of a float32: it is its own
        assert real(float(token)).encode() == token, token
    state = decode(line[:-1])
    assert isinstance(state, State)
    assert state.applied_seq == 16_777_215  # exact: a REAL holds every 24-bit seq
    assert state.hand_mm[1] == float(np.format_float_positional(np.float32(-379.99895215034485)))
    assert state.hand_mm[2] == 0.0  # 8.3e-14 mm: below the 12 decimals written
    assert state.plant_time_s == 0.06
    assert abs(state.hand_px[0] - 0.5762723938729583) < 1e-7  # type: ignore[index]


def test_replies_carry_their_re_through_a_real_and_a_welcome_its_period_exactly() -> None:
    dialect = VplusDialect()
    line = dialect.encode(Welcome(0, 0.5, 16_777_215, "hilbench/1", 0.016, 0.048, 1e3))
    assert line == b"WELCOME 0 0.5 16777215 hilbench/1 0.016 0.048 1000\r\n"
    welcome = decode(line[:-1])  # what the splitter hands on: the CR is decode's to drop
    assert welcome == Welcome(0, 0.5, 16_777_215, "hilbench/1", 0.016, 0.048, 1000.0)
    assert decode(dialect.encode(Ack(0, 0.5, 12))[:-1]) == Ack(0, 0.5, 12)
    assert dialect.encode(Err(0, 0.5, -1, "malformed", "x")) == b"ERR 0 0.5 -1 malformed x\r\n"


def test_a_number_beyond_single_precision_cannot_be_sent() -> None:
    with pytest.raises(ValueError, match="single-precision"):
        real(1e39)


def test_a_seq_start_outside_24_bits_is_one_clear_error() -> None:
    with pytest.raises(ConfigError, match=r"vplus seq_start = 16777216: must be in 0\.\.16777215"):
        VplusDialect(seq_start=2**24)


def test_the_fragmenter_cuts_lines_in_two_or_three_and_holds_a_push_at_most_one_line() -> None:
    lines = [f"STATE {k} 0.5 -1 t={k}\r\n".encode() for k in range(400)]
    sent: list[bytes] = []
    held_in_a_row = 0
    fragmenter = Fragmenter(random.Random(7))
    for k, line in enumerate(lines):
        pieces = fragmenter.pieces(line, push=k % 3 != 0)
        if not pieces:
            held_in_a_row += 1
            assert held_in_a_row == 1  # never held twice in a row
            continue
        held_in_a_row = 0
        assert 2 <= len(pieces) <= 3
        assert all(pieces)
        sent += pieces
    assert b"".join(sent) == b"".join(lines[: len(lines) - held_in_a_row])  # nothing lost
    assert 30 < fragmenter.held < 80  # about a fifth of the 266 pushes


def test_a_held_push_is_released_alone_unless_a_line_took_it_along() -> None:
    fragmenter = Fragmenter(random.Random(3), hold_probability=1.0)
    first, second, ack = b"STATE 1 0.1 -1\r\n", b"STATE 2 0.2 -1\r\n", b"ACK 3 0.2 9\r\n"
    assert fragmenter.pieces(first, push=True) == []
    assert b"".join(fragmenter.release(fragmenter.held)) == first  # no line came: alone
    assert fragmenter.release(1) == []  # (once)
    assert fragmenter.pieces(second, push=True) == []
    assert b"".join(fragmenter.pieces(ack, push=False)) == second + ack  # taken along
    assert fragmenter.release(2) == []  # the timer of a hold already sent does nothing
    assert (fragmenter.held, fragmenter.released) == (2, 1)


def test_a_held_push_reaches_the_peer_alone_once_its_hold_is_up() -> None:
    import socket

    from drivers.socket.connection import Connection

    server_end, client_end = socket.socketpair()
    conn = Connection(server_end, "peer", dialect=VplusDialect(hold_s=0.0))
    assert conn._fragments is not None
    conn._fragments.hold_probability = 1.0  # hold every push
    try:
        assert conn.send(_state())
        client_end.settimeout(5.0)
        data = b""
        while not data.endswith(b"\r\n"):
            data += client_end.recv(4096)
        assert data.startswith(b"STATE 0 ")
        assert conn._fragments.released == 1
    finally:
        client_end.close()
        server_end.close()


@pytest.mark.parametrize("hold_ms", [-1.0, 1001.0, float("nan")])
def test_a_hold_outside_0_to_1000_ms_is_one_clear_error(hold_ms: float) -> None:
    with pytest.raises(ConfigError, match=r"vplus hold = .* ms: must be in 0\.\.1000 ms"):
        VplusDialect(hold_s=hold_ms / 1e3)


def test_a_seeded_fragmenter_cuts_the_same_pieces_on_every_run() -> None:
    lines = [f"ACK {k} 0.5 {k}\r\n".encode() for k in range(50)]

    def cut(seed: int) -> list[list[bytes]]:
        fragmenter = VplusDialect(seed=seed).fragmenter(3)
        return [fragmenter.pieces(line, push=k % 2 == 0) for k, line in enumerate(lines)]

    assert cut(1) == cut(1)
    assert cut(1) != cut(2)


def test_the_vplus_server_numbers_its_messages_from_seq_start_and_wraps_after_16777215() -> None:
    with running_server(server_options={"dialect": VplusDialect(seq_start=MAX_SEQ - 1)}) as server:
        client = RawClient(server.address)
        client.send(b"HELLO 1 0.0 hilbench/1 lockstep 0.02\n")
        welcome = client.line()
        assert welcome is not None
        assert welcome.startswith(b"WELCOME 16777214 ")
        assert welcome.endswith(b"\r")  # CR LF
        ack = client.request("ENABLE 2 0.0")
        assert isinstance(ack, Ack)
        assert (ack.seq, ack.re) == (MAX_SEQ, 2)
        ack = client.request("VEL 3 0.0 10 0 0")
        assert isinstance(ack, Ack)
        assert ack.seq == 0  # wrapped
        state = client.request("STEP 4 0.0")
        assert isinstance(state, State)
        assert (state.seq, state.applied_seq, state.plant_time_s) == (1, 3, 0.02)
        client.close()


@pytest.mark.parametrize("dialect", [None, VplusDialect()], ids=["plain", "vplus"])
def test_the_robot_accepts_a_command_seq_that_wraps_and_refuses_one_from_before_the_wrap(
    dialect: VplusDialect | None,
) -> None:
    with running_server(server_options={"dialect": dialect}) as server:
        client = RawClient(server.address)
        client.request("HELLO 1 0.0 hilbench/1 lockstep 0.02")
        client.request("ENABLE 2 0.0")
        assert isinstance(client.request("VEL 16777215 0.0 10 0 0"), Ack)
        assert isinstance(client.request("VEL 0 0.0 10 0 0"), Ack)  # after 16777215 comes 0
        state = client.request("STEP 3 0.0")
        assert isinstance(state, State)
        assert state.applied_seq == 0
        for before in ("16777215", "8388608"):  # behind, and exactly half way round
            refused = client.request(f"VEL {before} 0.0 10 0 0")
            assert isinstance(refused, Err)
            assert (refused.code, refused.re) == ("stale", int(before))
        assert isinstance(client.request("VEL 8388607 0.0 10 0 0"), Ack)  # the farthest ahead
        client.close()


def test_the_vplus_server_reads_a_request_as_one_v_plus_string_of_128_bytes() -> None:
    with running_server(server_options={"dialect": VplusDialect()}) as server:
        client = RawClient(server.address)
        client.request("HELLO 1 0.0 hilbench/1 lockstep 0.02")
        fits = "STATE? 2 0." + "0" * (127 - len("STATE? 2 0."))  # 127 characters and the LF
        assert isinstance(client.request(fits), State)
        too_long = fits + "0"
        refused = client.request(too_long)
        assert isinstance(refused, Err)
        assert refused.code == "oversized"
        assert "128 bytes" in refused.text
        client.close()


@pytest.mark.parametrize("dialect", [None, VplusDialect()], ids=["plain", "vplus"])
def test_the_server_accepts_requests_ending_in_crlf(dialect: VplusDialect | None) -> None:
    with running_server(server_options={"dialect": dialect}) as server:
        client = RawClient(server.address)
        client.send(b"HELLO 1 0.0 hilbench/1 lockstep 0.02\r\nENABLE 2 0.0\r\n")
        assert isinstance(client.message(), Welcome)
        assert isinstance(client.message(), Ack)
        client.close()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--vplus-seq-start", "5"], "--vplus-hold-ms need --robot-dialect vplus"),
        (["--vplus-hold-ms", "5"], "--vplus-hold-ms need --robot-dialect vplus"),
        (["--robot-dialect", "vplus", "--transport", "can"], "vplus needs --transport socket"),
    ],
)
def test_a_vplus_option_out_of_place_is_one_error_line_and_exit_2(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["plant", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith("hil-bench: error: ")
    assert message in err


@pytest.mark.parametrize(
    ("option", "value", "refusal"),
    [
        *(("--vplus-hold-ms", v, "is not a number of ms in 0..1000")
          for v in ("-1", "1000.5", "nan", "inf", "soon")),
        *(("--vplus-seq-start", v, "is not an integer in 0..16777215")
          for v in ("16777216", "-1", "near")),
    ],
)  # fmt: skip
def test_a_bad_vplus_value_is_a_usage_error_before_anything_starts(
    option: str, value: str, refusal: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["plant", "--robot-dialect", "vplus", option, value])
    assert exit_info.value.code == 2
    out, err = capsys.readouterr()
    assert out == ""  # (no banner: nothing was built)
    assert err.strip().splitlines()[-1].endswith(f"argument {option}: {value!r} {refusal}")
