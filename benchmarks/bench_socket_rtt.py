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

    .venv/bin/python benchmarks/bench_socket_rtt.py                  # 62.5 Hz and 1 kHz
    .venv/bin/python benchmarks/bench_socket_rtt.py --n 500 --rates 250

Not a test: the figures depend on the machine and its load.
"""

from __future__ import annotations

import argparse
import platform
import random
import time

import numpy as np
from _servers import socket_plant_address

from drivers.socket import SocketDriver
from drivers.socket.messages import State, StateRequest
from drivers.types import Command


def stats_us(values_s: list[float]) -> str:
    """p50 / p99 / max in microseconds."""
    a = np.asarray(values_s) * 1e6
    return (
        f"p50 {np.percentile(a, 50):8.1f}  p99 {np.percentile(a, 99):8.1f}  "
        f"max {a.max():8.1f} us  (n={a.size})"
    )


def measure(host: str, port: int, n: int, servo_s: float) -> dict[str, list[float]]:
    """The three round trips over ``n`` commands."""
    ack_s: list[float] = []
    state_s: list[float] = []
    rng = random.Random(1)
    with SocketDriver(host, port, time_mode="realtime") as driver:
        link = driver._link
        assert link is not None
        for seq in range(n):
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
        for _ in range(3):
            driver.read()
        apply_s = [latency for _, latency in driver.latencies]
    return {"ack": ack_s, "state": state_s, "apply": apply_s}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=2000, help="commands per servo rate")
    parser.add_argument("--rates", default="62.5,1000", help="servo rates, Hz, comma-separated")
    args = parser.parse_args()
    print(
        f"socket RTT on {platform.node()} ({platform.processor() or platform.machine()}), "
        f"Python {platform.python_version()}, loopback TCP with TCP_NODELAY"
    )
    print("client: SocketDriver in real time; server: hil-bench plant subprocess")
    for rate_hz in (float(r) for r in args.rates.split(",")):
        plant = socket_plant_address("--servo-rate-hz", str(rate_hz), "--watchdog-ms", "1000")
        with plant as (host, port):
            result = measure(host, port, args.n, 1.0 / rate_hz)
        print(f"\nservo {rate_hz:g} Hz ({1e3 / rate_hz:.1f} ms cycle):")
        print(f"  ack   VEL -> ACK                 {stats_us(result['ack'])}")
        print(f"  state STATE? -> STATE            {stats_us(result['state'])}")
        print(f"  apply VEL -> STATE applied       {stats_us(result['apply'])}")
        p99_ack_us = float(np.percentile(result["ack"], 99)) * 1e6
        verdict = "meets" if p99_ack_us <= 1000.0 else "MISSES"
        print(f"  target p99 <= 1 ms (transport round trip, ack): {verdict}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
