"""CAN round trips via python-can-remote: a can_remote server and the plant node as subprocesses.

It starts ``python -m can_remote -i virtual -H 127.0.0.1 -p 0`` (a virtual bus
behind a websocket server on loopback) and ``hil-bench plant --transport can
--can-interface remote`` on it, connects a :class:`CanDriver` (a third
websocket client of the same virtual bus), and measures on the client's
monotonic clock (each frame stamped on arrival by the driver's receiver thread):

* ``apply``  -- lockstep: COMMAND sent -> the STATE_APPLIED frame reporting it
  applied (between them: a CTRL_HEARTBEAT and a STEP frame, one plant step of
  ``--period-ms``, and the node's five STATE frames). The driver's
  ``latencies_s``; this is the "command -> state showing it applied" round
  trip the 3 ms target is about;
* ``nack``   -- a COMMAND without a session -> the node's ERROR reply: the bare
  transport round trip (client -> server -> node -> server -> client) with the
  node's decode and encode, no plant work;
* ``rt``     -- real time at each servo rate: COMMAND sent at a random phase ->
  the first STATE_APPLIED showing it applied; includes the wait for the next
  servo cycle (uniform in ``[0, servo period]``).

    .venv/bin/python benchmarks/bench_can_rtt.py                       # 2000 commands
    .venv/bin/python benchmarks/bench_can_rtt.py --n 500 --rates 62.5 --n-realtime 200

Not a test: the figures depend on the machine and its load.
"""

from __future__ import annotations

import argparse
import platform
import random
import time
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
from _servers import can_plant, can_remote_server

from drivers.can import CanDriver
from drivers.can.bus import CanLink, open_bus
from drivers.can.codec import decode, encode
from drivers.can.e2e import E2eSession
from drivers.can.messages import ErrorFrame, VelocityCommand
from drivers.types import Command
from hil_bench.errors import ProtocolError


@contextmanager
def plant_node(url: str, rate_hz: float) -> Iterator[None]:
    """``hil-bench plant --transport can`` on the remote bus (watchdog 1 s for the benchmark)."""
    with can_plant(url, "--servo-rate-hz", str(rate_hz), "--watchdog-ms", "1000"):
        yield


def stats_us(values_s: list[float]) -> str:
    """p50 / p99 / max in microseconds."""
    a = np.asarray(values_s) * 1e6
    return (
        f"p50 {np.percentile(a, 50):8.1f}  p99 {np.percentile(a, 99):8.1f}  "
        f"max {a.max():8.1f} us  (n={a.size})"
    )


def measure_lockstep(url: str, n: int, period_s: float) -> list[float]:
    """COMMAND -> STATE_APPLIED over ``n`` lockstep steps."""
    with CanDriver("remote", url, client_id=21, period_s=period_s) as driver:
        for seq in range(n):
            driver.write(Command(seq, (1.0 if seq % 2 else -1.0, 0.0, 0.0), 0.0))
            driver.advance(period_s)
            driver.read()
        return list(driver.latencies_s)


def measure_nack(url: str, n: int) -> list[float]:
    """A COMMAND with no session open -> the node's ERROR reply, ``n`` times."""
    link = CanLink(open_bus("remote", url))
    link.start_receiver()
    rtt: list[float] = []
    try:
        for seq in range(n):
            t0 = time.perf_counter()
            command = VelocityCommand(0.0, 0.0, 0.0, counter=seq % 16, seq=seq % 1024)
            link.send(encode(command, e2e=E2eSession(21, 0)))  # refused: NO_SESSION
            while True:
                item = link.get(1.0)
                if item is None:
                    raise RuntimeError("no ERROR reply within 1 s")
                arrival_s, frame = item
                try:
                    if isinstance(decode(frame), ErrorFrame):
                        break
                except ProtocolError:
                    continue
            rtt.append(arrival_s - t0)
    finally:
        link.close()
    return rtt


def measure_realtime(url: str, n: int, servo_s: float) -> list[float]:
    """Real time: COMMAND at a random phase -> the first STATE_APPLIED showing it applied."""
    rng = random.Random(1)
    with CanDriver("remote", url, client_id=22, time_mode="realtime") as driver:
        for seq in range(n):
            driver.read()
            time.sleep(rng.uniform(0.0, servo_s))  # a random phase within the servo cycle
            driver.write(Command(seq, (rng.uniform(-5.0, 5.0), 0.0, 0.0), 0.0))
            driver.advance(0.02)  # the heartbeat
        end = time.perf_counter() + 5 * servo_s + 0.05
        while time.perf_counter() < end:
            driver.read()
        return list(driver.latencies_s)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=2000, help="lockstep commands and nack probes")
    parser.add_argument("--period-ms", type=float, default=4.0, help="lockstep period, ms")
    parser.add_argument("--rates", default="62.5,1000", help="real-time servo rates, Hz")
    parser.add_argument("--n-realtime", type=int, default=500, help="commands per servo rate")
    args = parser.parse_args()
    print(
        f"CAN RTT via python-can-remote on {platform.node()} "
        f"({platform.processor() or platform.machine()}), Python {platform.python_version()}"
    )
    print(
        "can_remote server (virtual bus) and hil-bench plant node as subprocesses on 127.0.0.1; "
        "client CanDriver, frames stamped on arrival (perf_counter) by its receiver thread"
    )
    target_met = True
    with can_remote_server() as url:
        with plant_node(url, 62.5):
            apply_s = measure_lockstep(url, args.n, args.period_ms / 1000.0)
            nack_s = measure_nack(url, args.n)
        print(f"\nlockstep, period {args.period_ms:g} ms:")
        print(f"  apply COMMAND -> STATE_APPLIED (with STEP + plant step) {stats_us(apply_s)}")
        print(f"  nack  COMMAND -> ERROR (bare transport round trip)     {stats_us(nack_s)}")
        p99_ms = float(np.percentile(apply_s, 99)) * 1e3
        target_met = p99_ms <= 3.0
        print(
            f"  target p99 <= 3 ms (apply): {'meets' if target_met else 'MISSES'} ({p99_ms:.2f} ms)"
        )
        for rate_hz in (float(r) for r in args.rates.split(",") if r):
            with plant_node(url, rate_hz):
                rt_s = measure_realtime(url, args.n_realtime, 1.0 / rate_hz)
            print(f"\nreal time, servo {rate_hz:g} Hz ({1e3 / rate_hz:.1f} ms cycle):")
            print(f"  rt    COMMAND -> STATE_APPLIED (incl. servo wait)  {stats_us(rt_s)}")
    return 0 if target_met else 1


if __name__ == "__main__":
    raise SystemExit(main())
