"""Real-time loop jitter: the fixed-period loop beside a naive ``time.sleep(h)`` loop.

Both loops run the same tick (loopback driver read, optional busy work standing
in for detection and control, write, advance) at the same period, in one
process, in alternating blocks so that both see the same machine load. For each
it prints p50 / p99 / max of ``|period error|`` (actual period minus nominal,
see ``docs/loop.md``) and, for the fixed loop, its deadline lateness and
overruns; then the ratio naive / fixed of the p99 and the issue's targets
(fixed p99 <= 200 us and <= 1/5 of the naive loop's).

    .venv/bin/python benchmarks/bench_loop_jitter.py                 # 50 Hz, 30 s each
    .venv/bin/python benchmarks/bench_loop_jitter.py --duration-s 5 --work-us 2000

Not a test: it takes ``2 * duration_s`` of wall time and its figures depend on
the machine and its load.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time
from dataclasses import dataclass

import numpy as np

from drivers.loopback import LoopbackDriver
from drivers.types import Command, Observation
from hil_bench.clock import MonotonicClock
from hil_bench.runtime import FixedPeriodLoop, Tick, TimeMode
from hil_bench.types import FloatArray, Vector3


def busy_wait_s(duration_s: float) -> None:
    """Burn CPU for ``duration_s`` seconds (stands in for detection and control)."""
    end = time.perf_counter() + duration_s
    while time.perf_counter() < end:
        pass


@dataclass
class Samples:
    """Period errors (s) gathered over blocks, plus the fixed loop's extras."""

    period_error_s: list[FloatArray]
    lateness_s: list[FloatArray]
    overruns: int = 0
    ticks: int = 0


def run_fixed_block(duration_s: float, period_s: float, work_s: float, spin_s: float) -> Samples:
    """One block of the fixed-period loop in real time."""

    def control(obs: Observation, tick: Tick) -> Vector3:
        if work_s > 0.0:
            busy_wait_s(work_s)
        return (0.0, 0.0, 0.0)

    with LoopbackDriver() as driver:
        loop = FixedPeriodLoop(
            driver,
            control,
            period_s=period_s,
            mode=TimeMode.REALTIME,
            clock=MonotonicClock(spin_s=spin_s),
            duration_s=duration_s,
        )
        result = loop.run()
    rec = result.record
    return Samples([rec.period_error_s()], [rec.lateness_s()], result.overruns, result.ticks)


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
    lateness = starts - starts[0] - period_s * np.arange(ticks)  # drift against a grid
    return Samples([np.diff(starts) - period_s], [lateness], 0, ticks)


def _stats_us(values_s: FloatArray) -> tuple[float, float, float]:
    a = np.abs(values_s) * 1e6
    p50, p99 = np.percentile(a, [50.0, 99.0])
    return float(p50), float(p99), float(a.max())


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; returns 0 if both targets are met, 1 otherwise."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration-s", type=float, default=30.0, help="per loop (s)")
    parser.add_argument("--period-s", type=float, default=0.02, help="sampling period h (s)")
    parser.add_argument("--block-s", type=float, default=5.0, help="alternate loops every (s)")
    parser.add_argument("--work-us", type=float, default=0.0, help="busy work per tick (us)")
    parser.add_argument("--spin-us", type=float, default=1000.0, help="spin before deadline")
    parser.add_argument(
        "--fifo", action="store_true", help="run both loops under SCHED_FIFO (needs privileges)"
    )
    args = parser.parse_args(argv)
    scheduling = "default (SCHED_OTHER)"
    if args.fifo:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
            scheduling = "SCHED_FIFO priority 10"
        except (OSError, AttributeError) as exc:
            print(f"--fifo: not permitted here ({exc}); running with default scheduling")
    h, work_s, spin_s = args.period_s, args.work_us * 1e-6, args.spin_us * 1e-6
    blocks = max(1, round(args.duration_s / args.block_s))
    block_s = args.duration_s / blocks

    load_before = " ".join(f"{x:.2f}" for x in os.getloadavg())
    fixed = Samples([], [])
    naive = Samples([], [])
    for b in range(blocks):
        order = ("fixed", "naive") if b % 2 == 0 else ("naive", "fixed")
        for which in order:
            if which == "fixed":
                s = run_fixed_block(block_s, h, work_s, spin_s)
                target = fixed
            else:
                s = run_naive_block(block_s, h, work_s)
                target = naive
            target.period_error_s += s.period_error_s
            target.lateness_s += s.lateness_s
            target.overruns += s.overruns
            target.ticks += s.ticks

    f_err, n_err = np.concatenate(fixed.period_error_s), np.concatenate(naive.period_error_s)
    f50, f99, fmax = _stats_us(f_err)
    n50, n99, nmax = _stats_us(n_err)
    l50, l99, lmax = _stats_us(np.concatenate(fixed.lateness_s))
    drift_ms = max(float(s[-1]) for s in naive.lateness_s) * 1e3
    print(f"loop jitter at {1.0 / h:g} Hz, {args.duration_s:g} s per loop in {blocks} blocks,")
    print(
        f"work {args.work_us:g} us/tick, spin {args.spin_us:g} us; Python {sys.version.split()[0]}"
    )
    print(f"machine: {platform.platform()}, {os.cpu_count()} CPUs; scheduling {scheduling}")
    print(f"load average before the run: {load_before}")
    print(f"{'|period error| (us)':28s} {'p50':>9s} {'p99':>9s} {'max':>9s} {'ticks':>7s}")
    print(f"{'fixed-period loop':28s} {f50:9.1f} {f99:9.1f} {fmax:9.1f} {fixed.ticks:7d}")
    print(f"{'naive time.sleep(h) loop':28s} {n50:9.1f} {n99:9.1f} {nmax:9.1f} {naive.ticks:7d}")
    print(f"{'fixed: lateness (us)':28s} {l50:9.1f} {l99:9.1f} {lmax:9.1f}")
    print(f"fixed: overruns {fixed.overruns}; naive: drift after one block {drift_ms:.1f} ms")
    ratio = n99 / f99 if f99 > 0 else math.inf
    ok_abs, ok_ratio = f99 <= 200.0, ratio >= 5.0
    print(f"p99 ratio naive/fixed: {ratio:.1f}x")
    print(
        f"target p99 <= 200 us: {'met' if ok_abs else 'NOT met'}; "
        f"target ratio >= 5: {'met' if ok_ratio else 'NOT met'}"
    )
    return 0 if ok_abs and ok_ratio else 1


if __name__ == "__main__":
    sys.exit(main())
