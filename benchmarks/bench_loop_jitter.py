"""Real-time loop jitter at 50 Hz, 500 Hz and 1 kHz: ours, the peers and the floor, quiet
and loaded.

At each rate, in one process, in alternating blocks so that every arm sees the same
machine, each loop runs the same tick (loopback driver read, optional busy work
standing in for detection and control, write, advance):

* ``ours``: the fixed-period loop with the default :class:`MonotonicClock` (its spin
  margin learned from its own sleeps' overshoot);
* ``fixed 1 ms``: the same loop with the old fixed 1 ms spin margin (the peer);
* ``naive``: ``while True: tick(); time.sleep(h)`` (the baseline the target is against);
* ``spin``: the same loop spinning the whole period (the floor: no sleep to wake from).

For each it prints p50 / p99 / max of ``|period error|`` (actual period minus nominal,
see ``docs/loop.md``), overruns, and the CPU it used (process CPU time over wall time,
% of one core), then the issue's targets for ``ours``: p99 <= 100 us at 50 Hz and at
500 Hz, and <= 1/10 of the naive loop's p99 in the same run.

``--load N`` runs everything twice, quiet and then with N processes busy-looping
beside it (the stated background job), and prints both side by side. ``--fifo``,
``--timerslack-ns`` and ``--cpus`` run the loops under those settings (``scheduled``),
all but the spin floor, which always runs at normal scheduling: a FIFO thread that
spins whole periods uses up Linux's real-time share (95 % of each second) and is
stopped for the rest, and the loops run after it in the same process then find the
share spent and wake late.

    .venv/bin/python benchmarks/bench_loop_jitter.py            # 50, 500, 1000 Hz, 20 s each
    .venv/bin/python benchmarks/bench_loop_jitter.py --load 1 --duration-s 30
    .venv/bin/python benchmarks/bench_loop_jitter.py --rates 50 --duration-s 30 --work-us 2000

Not a test: it takes ``rates x 4 x duration_s`` of wall time (twice with ``--load``)
and its figures depend on the machine and its load.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from drivers.loopback import LoopbackDriver
from drivers.types import Command, Observation
from hil_bench.clock import MonotonicClock, WaitStats
from hil_bench.runtime import FixedPeriodLoop, Tick, TimeMode
from hil_bench.scheduling import SchedulingRequest, normally_scheduled, scheduled
from hil_bench.types import FloatArray, Vector3

ARMS = ("ours", "fixed 1 ms", "naive", "spin")
_SPIN_WHOLE_PERIOD_S = 1.0  # a margin longer than any period: never sleeps


def busy_wait_s(duration_s: float) -> None:
    """Burn CPU for ``duration_s`` seconds (stands in for detection and control)."""
    end = time.perf_counter() + duration_s
    while time.perf_counter() < end:
        pass


@dataclass
class Samples:
    """Period errors (s) gathered over blocks, with overruns, ticks and CPU use."""

    period_error_s: list[FloatArray] = field(default_factory=list)
    overruns: int = 0
    ticks: int = 0
    cpu_s: float = 0.0
    wall_s: float = 0.0

    def add(self, other: Samples) -> None:
        self.period_error_s += other.period_error_s
        self.overruns += other.overruns
        self.ticks += other.ticks
        self.cpu_s += other.cpu_s
        self.wall_s += other.wall_s


def _timed(block: Callable[[], Samples]) -> Samples:
    cpu0, wall0 = time.process_time(), time.perf_counter()
    samples = block()
    samples.cpu_s, samples.wall_s = time.process_time() - cpu0, time.perf_counter() - wall0
    return samples


def run_loop_block(
    duration_s: float, period_s: float, work_s: float, clock: MonotonicClock
) -> Samples:
    """One block of the fixed-period loop in real time on ``clock``."""

    def control(obs: Observation, tick: Tick) -> Vector3:
        if work_s > 0.0:
            busy_wait_s(work_s)
        return (0.0, 0.0, 0.0)

    with LoopbackDriver() as driver:
        loop = FixedPeriodLoop(driver, control, period_s=period_s, mode=TimeMode.REALTIME,
                               clock=clock, duration_s=duration_s)  # fmt: skip
        result = loop.run()
    return Samples([result.record.period_error_s()], result.overruns, result.ticks)


def run_naive_block(duration_s: float, period_s: float, work_s: float) -> Samples:
    """One block of ``while True: tick(); time.sleep(h)``."""
    ticks = math.ceil(duration_s / period_s - 1e-9)
    starts = np.empty(ticks)
    with LoopbackDriver() as driver:
        for k in range(ticks):
            starts[k] = time.perf_counter()
            driver.read()
            if work_s > 0.0:
                busy_wait_s(work_s)
            driver.write(Command(k, (0.0, 0.0, 0.0), starts[k]))
            driver.advance(period_s)
            time.sleep(period_s)
    return Samples([np.diff(starts) - period_s], 0, ticks)


def _stats_us(values_s: list[FloatArray]) -> tuple[float, float, float]:
    a = np.abs(np.concatenate(values_s)) * 1e6
    p50, p99 = np.percentile(a, [50.0, 99.0])
    return float(p50), float(p99), float(a.max())


def run_rate(
    rate_hz: float, duration_s: float, block_s: float, work_s: float
) -> tuple[dict[str, Samples], WaitStats]:
    """Every arm at one rate, in alternating blocks (each arm keeps its own clock); and
    what ours's clock learned."""
    h = 1.0 / rate_hz
    clocks = {"ours": MonotonicClock(), "fixed 1 ms": MonotonicClock(spin_s=1e-3),
              "spin": MonotonicClock(spin_s=_SPIN_WHOLE_PERIOD_S)}  # fmt: skip
    blocks = max(1, round(duration_s / block_s))
    each_s = duration_s / blocks
    arms = {arm: Samples() for arm in ARMS}
    for b in range(blocks):
        order = ARMS if b % 2 == 0 else tuple(reversed(ARMS))
        for arm in order:
            if arm == "naive":
                arms[arm].add(_timed(lambda: run_naive_block(each_s, h, work_s)))
            elif arm == "spin":  # the floor spins whole periods: never as FIFO (see below)
                with normally_scheduled():
                    arms[arm].add(_timed(lambda: run_loop_block(each_s, h, work_s, clocks["spin"])))
            else:
                clock = clocks[arm]
                arms[arm].add(_timed(lambda c=clock: run_loop_block(each_s, h, work_s, c)))  # type: ignore[misc]
    return arms, clocks["ours"].wait_stats()


def _start_load(processes: int) -> list[subprocess.Popen[bytes]]:
    burn = "while True: pass"
    return [subprocess.Popen([sys.executable, "-c", burn]) for _ in range(processes)]


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; returns 0 if ours meets the targets on the quiet machine."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rates", default="50,500,1000", help="loop rates, Hz (comma-separated)")
    # (20 s: 1000 periods at 50 Hz, whose p99 is the tenth-worst; the clock warms up
    # over its first 1024 sleeps)
    parser.add_argument("--duration-s", type=float, default=20.0, help="per arm and rate (s)")
    parser.add_argument("--block-s", type=float, default=2.5, help="alternate arms every (s)")
    parser.add_argument("--work-us", type=float, default=0.0, help="busy work per tick (us)")
    parser.add_argument("--load", type=int, default=0, help="also run with N busy processes")
    parser.add_argument("--fifo", type=int, metavar="PRIO", help="SCHED_FIFO at this priority")
    parser.add_argument("--timerslack-ns", type=int, help="the loop thread's timer slack")
    parser.add_argument("--cpus", help="CPUs the loop thread may use (comma-separated)")
    args = parser.parse_args(argv)
    rates = [float(r) for r in args.rates.split(",")]
    cpus = [int(c) for c in args.cpus.split(",")] if args.cpus else None
    request = SchedulingRequest(args.fifo, cpus, args.timerslack_ns)
    phases = ["quiet"] + ([f"loaded ({args.load} busy-looping processes)"] if args.load else [])
    results: dict[str, dict[float, tuple[dict[str, Samples], WaitStats]]] = {}
    loads: dict[str, tuple[float, float]] = {}
    holding: dict[str, object] = {}
    for phase in phases:
        # the load first, so that it keeps the normal scheduling the loops are asked off
        load = _start_load(args.load) if phase != "quiet" else []
        try:
            before = os.getloadavg()[0]
            with scheduled(request) as holding:
                results[phase] = {r: run_rate(r, args.duration_s, args.block_s, args.work_us * 1e-6)
                                  for r in rates}  # fmt: skip
            loads[phase] = (before, os.getloadavg()[0])
        finally:
            for process in load:
                process.kill()
                process.wait()
    print(f"loop jitter, {args.duration_s:g} s per arm and rate in {args.block_s:g} s blocks, "
          f"work {args.work_us:g} us/tick; Python {sys.version.split()[0]}")  # fmt: skip
    print(f"machine: {platform.platform()}, {os.cpu_count()} CPUs; scheduling {holding}"
          + ("; the spin floor at normal scheduling" if args.fifo is not None else ""))  # fmt: skip
    met = True
    for phase, by_rate in results.items():
        print(f"\n{phase}: load average {loads[phase][0]:.2f} before, {loads[phase][1]:.2f} after")
        print(f"  {'rate':>6s} {'arm':11s} {'p50 us':>8s} {'p99 us':>8s} {'max us':>9s} "
              f"{'ticks':>6s} {'overruns':>8s} {'CPU %':>6s}")  # fmt: skip
        for rate, (arms, learned) in by_rate.items():
            for arm, s in arms.items():
                p50, p99, mx = _stats_us(s.period_error_s)
                cpu = 100.0 * s.cpu_s / s.wall_s if s.wall_s > 0 else math.nan
                print(f"  {rate:6g} {arm:11s} {p50:8.1f} {p99:8.1f} {mx:9.1f} {s.ticks:6d} "
                      f"{s.overruns:8d} {cpu:6.1f}")  # fmt: skip
            ours = _stats_us(arms["ours"].period_error_s)[1]
            naive = _stats_us(arms["naive"].period_error_s)[1]
            ratio = naive / ours if ours > 0 else math.inf
            verdicts = [f"ours p99 / naive p99 = 1/{ratio:.1f}",
                        f"ours's margin at the end {learned.margin_s * 1e3:.2f} ms, "
                        f"slept in {learned.sleeps} of {learned.waits} waits"]  # fmt: skip
            if phase == "quiet" and rate in (50.0, 500.0):
                ok = ours <= 100.0 and ratio >= 10.0
                met &= ok
                verdicts.append(f"targets (<= 100 us, <= 1/10 naive) {'met' if ok else 'NOT met'}")
            print(f"  {rate:6g} {'':11s} " + "; ".join(verdicts))
    return 0 if met else 1


if __name__ == "__main__":
    sys.exit(main())
