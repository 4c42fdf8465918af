"""Socket round trips against a real-time plant server process on loopback.

For each servo rate it starts ``hil-bench plant --transport socket --port 0
--servo-rate-hz R`` as a subprocess, connects a :class:`SocketDriver` in real
time, and over ``--n`` commands measures, on the client's monotonic clock:

* ``ack``   -- VEL sent -> its ACK received: the transport round trip plus the
  server's decode, safety checks and encode (what the 1 ms target is about);
* ``state`` -- ``STATE?`` sent -> the STATE reply received (the same, plus a
  full state report: pose, joints, features, ground truth);
* ``apply`` -- VEL sent -> the first pushed STATE showing it applied
  (``last_applied_seq``), the driver's ``latency_s``. A command is applied at
  the next servo cycle, so this includes the wait for it: uniform in
  ``[0, servo period]`` when commands are sent at random phase, as here.

and, as the floor, ``echo``: the same VEL line sent by a raw blocking socket to
``echo_server.py`` (a bare threaded echo server with TCP_NODELAY: no decoding, no
checks, no plant), the ACK-sized answer received. The two are interleaved in blocks
of 50 commands, so both see the machine in the same state.

    .venv/bin/python benchmarks/bench_socket_rtt.py                  # 62.5 Hz and 1 kHz
    .venv/bin/python benchmarks/bench_socket_rtt.py --n 500 --rates 250

After them, ``raw``: a minimal blocking client (a plain socket, ``readline``, no
driver) on its own session with the same server, the same VEL lines at the same
random gaps: what the plant server costs without our client (not interleaved).

``--fifo PRIORITY`` runs the plant server (``--fifo-priority``), the echo server and
this client SCHED_FIFO at that priority: both arms scheduled as a real-time cell's.

Targets (issue 16): ack p99 <= 1 ms, and <= 2.5 x the echo floor's p99.

Not a test: the figures depend on the machine and its load.
"""

from __future__ import annotations

import argparse
import os
import platform
import random
import socket
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
from _servers import socket_plant_address, start, stop

from drivers.socket import SocketDriver
from drivers.socket.messages import State, StateRequest
from drivers.types import Command
from hil_bench.scheduling import SchedulingRequest, scheduled


def stats_us(values_s: list[float]) -> str:
    """p50 / p99 / max in microseconds."""
    a = np.asarray(values_s) * 1e6
    return (
        f"p50 {np.percentile(a, 50):8.1f}  p99 {np.percentile(a, 99):8.1f}  "
        f"max {a.max():8.1f} us  (n={a.size})"
    )


BLOCK = 50  # commands per arm before switching to the other


@contextmanager
def echo_server(*extra: str) -> Iterator[tuple[str, int]]:
    """``echo_server.py`` on a free port; yields its ``(host, port)``."""
    script = Path(__file__).resolve().parent / "echo_server.py"
    proc, match = start([sys.executable, str(script), *extra], r"listening on (\S+):(\d+)")
    try:
        yield match.group(1), int(match.group(2))
    finally:
        stop(proc)


def _echo_block(
    sock: socket.socket, seqs: range, rng: random.Random, servo_s: float
) -> list[float]:
    """One block of VEL lines to the echo server: send -> answer, s."""
    out: list[float] = []
    for seq in seqs:
        time.sleep(rng.uniform(0.0, servo_s))
        line = f"VEL {seq} {time.monotonic():.6f} {rng.uniform(-5.0, 5.0):.6f},0,0\n".encode()
        t0 = time.perf_counter()
        sock.sendall(line)
        data = b""
        while not data.endswith(b"\n"):
            data += sock.recv(4096)
        out.append(time.perf_counter() - t0)
    return out


def measure_raw(host: str, port: int, n: int, servo_s: float) -> list[float]:
    """VEL -> ACK of a minimal blocking client on its own real-time session, s."""
    rng = random.Random(2)
    out: list[float] = []
    with socket.create_connection((host, port)) as sock:
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        lines = sock.makefile("rb")

        def request(text: str) -> list[str]:
            sock.sendall(text.encode() + b"\n")
            while True:
                words = lines.readline().decode().split()
                if words[0] != "STATE" or words[3] != "-1":  # not a pushed STATE
                    return words

        assert request("HELLO 1 0.0 hilbench/1 realtime 0")[0] == "WELCOME"
        assert request("ENABLE 2 0.0")[0] == "ACK"
        for k in range(n):
            time.sleep(rng.uniform(0.0, servo_s))
            line = f"VEL {k + 3} {time.monotonic():.6f} {rng.uniform(-5.0, 5.0):.6f} 0 0"
            t0 = time.perf_counter()
            words = request(line)
            out.append(time.perf_counter() - t0)
            assert words[0] == "ACK", words
        request(f"BYE {n + 3} 0.0")
    return out


def measure(
    host: str, port: int, echo: tuple[str, int], n: int, servo_s: float
) -> dict[str, list[float]]:
    """The three round trips over ``n`` commands, and ``n`` echo round trips, interleaved."""
    ack_s: list[float] = []
    state_s: list[float] = []
    echo_s: list[float] = []
    rng = random.Random(1)
    echo_sock = socket.create_connection(echo)
    echo_sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    with echo_sock, SocketDriver(host, port, time_mode="realtime") as driver:
        link = driver._link
        assert link is not None
        for start_seq in range(0, n, BLOCK):
            block = range(start_seq, min(start_seq + BLOCK, n))
            for seq in block:
                driver.read()
                time.sleep(rng.uniform(0.0, servo_s))  # a random phase within the servo cycle
                t0 = time.perf_counter()
                driver.write(Command(seq, (rng.uniform(-5.0, 5.0), 0.0, 0.0), 0.0))
                ack_s.append(time.perf_counter() - t0)
                if seq % 4 == 0:
                    t0 = time.perf_counter()
                    link.send(StateRequest(10_000_000 + seq, link.clock()))
                    assert isinstance(link.reply(1.0).message, State)
                    state_s.append(time.perf_counter() - t0)
            # wait for the block's last command to show applied (so its latency is not
            # stretched by the echo block, during which the driver reads nothing)
            for _ in range(20):
                if driver.latency_of(block[-1]) is not None:
                    break
                driver.read()
            echo_s.extend(_echo_block(echo_sock, block, rng, servo_s))
        for _ in range(3):
            driver.read()
        apply_s = [latency for _, latency in driver.latencies]
    return {"ack": ack_s, "state": state_s, "apply": apply_s, "echo": echo_s}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=2000, help="commands per servo rate")
    parser.add_argument("--rates", default="62.5,1000", help="servo rates, Hz, comma-separated")
    parser.add_argument(
        "--fifo", type=int, metavar="PRIORITY", help="server, floor and client SCHED_FIFO"
    )
    args = parser.parse_args()
    fifo = () if args.fifo is None else ("--fifo-priority", str(args.fifo))
    echo_fifo = () if args.fifo is None else ("--fifo", str(args.fifo))
    print(
        f"socket RTT on {platform.node()} ({platform.processor() or platform.machine()}), "
        f"Python {platform.python_version()}, loopback TCP with TCP_NODELAY"
    )
    print("client: SocketDriver in real time; server: hil-bench plant subprocess")
    print("floor: a raw blocking client to echo_server.py (bare threaded echo, TCP_NODELAY)")
    print(
        "scheduling: "
        + ("normal" if args.fifo is None else f"SCHED_FIFO {args.fifo}: server, floor, client")
    )
    load_before = os.getloadavg()
    for rate_hz in (float(r) for r in args.rates.split(",")):
        plant = socket_plant_address(
            "--servo-rate-hz", str(rate_hz), "--watchdog-ms", "1000", *fifo
        )
        # this client too (its driver's threads, started in the block, inherit it)
        client = scheduled(SchedulingRequest(fifo_priority=args.fifo), {"fifo_priority": "--fifo"})
        with plant as (host, port), echo_server(*echo_fifo) as echo, client:
            result = measure(host, port, echo, args.n, 1.0 / rate_hz)
            result["raw"] = measure_raw(host, port, args.n, 1.0 / rate_hz)
        print(f"\nservo {rate_hz:g} Hz ({1e3 / rate_hz:.1f} ms cycle):")
        print(f"  ack   VEL -> ACK                 {stats_us(result['ack'])}")
        print(f"  state STATE? -> STATE            {stats_us(result['state'])}")
        print(f"  apply VEL -> STATE applied       {stats_us(result['apply'])}")
        print(f"  echo  VEL -> echo (the floor)    {stats_us(result['echo'])}")
        print(f"  raw   VEL -> ACK, blocking client {stats_us(result['raw'])}")
        p99_ack_us = float(np.percentile(result["ack"], 99)) * 1e6
        p99_echo_us = float(np.percentile(result["echo"], 99)) * 1e6
        ratio = p99_ack_us / p99_echo_us
        verdict = "meets" if p99_ack_us <= 1000.0 and ratio <= 2.5 else "MISSES"
        print(
            f"  ack p99 / echo p99 = {ratio:.2f}; target p99 <= 1 ms and <= 2.5 x the floor: "
            f"{verdict}"
        )
    load_after = os.getloadavg()
    print(
        f"\nload average before / after: {' '.join(f'{v:.2f}' for v in load_before)} / "
        f"{' '.join(f'{v:.2f}' for v in load_after)}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
