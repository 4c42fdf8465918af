"""Sweep scaling: 64 lockstep ``paper-static`` points, serial and on each executor.

In one run, interleaved over ``--repeats``:

* serial: ``run_point`` for each point, one after another, in this process (the floor
  a sweep's machinery is measured against);
* ``local:1`` and ``local:2``: ``run_sweep`` on a process pool;
* ``dask-local:2``: ``run_sweep`` on a Dask LocalCluster of two worker processes
  (started outside the timing, as a long-lived cluster would be; its start-up, which
  includes each worker's imports, is printed on its own, with the speed-up it leaves
  when counted in);
* ``dask defaults:2``: the same on a LocalCluster as Dask makes it by default (its
  profiler on, workers not warmed): the peer, what a user passing
  ``client.get_executor()`` gets.

Prints each one's median and range of wall seconds, the speed-up over serial and the
per-point overhead, and the load average before and after. ``--memory`` also runs a
64-point and a 1000-point sweep of 0.2 s points on ``local:2`` in fresh client
processes and prints the client's max RSS for each.

    .venv/bin/python benchmarks/bench_sweep_scaling.py [--repeats 3] [--points 64] [--memory]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from distributed import Client, LocalCluster  # noqa: E402

from hil_bench.executors import open_executor  # noqa: E402
from hil_bench.sweep import grid, parse_vary, point_overrides, run_point, run_sweep  # noqa: E402

_CHILD = """
import json, resource, sys, tempfile
from hil_bench.executors import open_executor
from hil_bench.sweep import parse_vary, run_sweep
points = int(sys.argv[1])
with tempfile.TemporaryDirectory() as tmp, open_executor("local:2") as executor:
    run_sweep("paper-static", [parse_vary("seed=" + ",".join(str(i) for i in range(points)))],
              tmp, overrides=["run.duration_s=0.2", "expect={}"], executor=executor,
              progress=False)
print(json.dumps({"max_rss_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}))
"""


def _axes(points: int) -> list:  # type: ignore[type-arg]
    return [parse_vary("seed=" + ",".join(str(i) for i in range(1, points + 1)))]


def _serial(points: int, tmp: Path) -> float:
    axes = _axes(points)
    started = time.perf_counter()
    for i, point in enumerate(grid(axes)):
        run_point("paper-static", ["expect={}", *point_overrides(axes, point)], str(tmp / f"p{i}"))
    return time.perf_counter() - started


def _sweep(points: int, tmp: Path, executor: object) -> float:
    started = time.perf_counter()
    run_sweep("paper-static", _axes(points), tmp, overrides=["expect={}"],
              executor=executor, progress=False)  # type: ignore[arg-type]  # fmt: skip
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--points", type=int, default=64)
    parser.add_argument("--memory", action="store_true")
    args = parser.parse_args()
    load_before = os.getloadavg()
    times: dict[str, list[float]] = {
        "serial": [], "local:1": [], "local:2": [], "dask-local:2": [], "dask defaults:2": [],
    }  # fmt: skip
    dask_start: list[float] = []
    for k in range(args.repeats):  # each arm in turn; the Dask client only in its own
        with tempfile.TemporaryDirectory() as tmp:
            base = Path(tmp)
            times["serial"].append(_serial(args.points, base / "serial"))
            for spec in ("local:1", "local:2"):
                with open_executor(spec) as pool:  # the pool's start counts
                    times[spec].append(_sweep(args.points, base / spec, pool))
            t0 = time.perf_counter()
            with open_executor("dask-local:2") as dask:
                dask_start.append(time.perf_counter() - t0)
                times["dask-local:2"].append(_sweep(args.points, base / "dask", dask))
            with (
                LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1",
                             dashboard_address=None) as cluster,  # type: ignore[no-untyped-call]
                Client(cluster) as client,  # type: ignore[no-untyped-call]
            ):  # fmt: skip
                times["dask defaults:2"].append(
                    _sweep(args.points, base / "dask-defaults", client.get_executor())
                )
        print(f"repeat {k + 1}: " + ", ".join(f"{n} {v[-1]:.2f} s" for n, v in times.items()))
    dask_start_s = statistics.median(dask_start)
    serial = statistics.median(times["serial"])
    print(f"\n{args.points} lockstep paper-static points, {args.repeats} interleaved repeats, "
          f"medians (range):")  # fmt: skip
    for name, values in times.items():
        median = statistics.median(values)
        overhead_ms = (median - serial / (2 if name.endswith(":2") else 1)) / args.points * 1e3
        print(
            f"  {name:15s} {median:6.2f} s ({min(values):.2f}-{max(values):.2f})  "
            f"speed-up {serial / median:4.2f} x  overhead {overhead_ms:+.1f} ms/point "
            "(over serial / workers)"
        )
    dask_with_start = statistics.median(
        t + s for t, s in zip(times["dask-local:2"], dask_start, strict=True)
    )
    print(
        f"  (the Dask LocalCluster's start-up, median, not in its time: {dask_start_s:.2f} s; "
        f"counted in: {dask_with_start:.2f} s, speed-up {serial / dask_with_start:4.2f} x)"
    )
    if args.memory:
        for points in (64, 1000):
            out = subprocess.run([sys.executable, "-c", _CHILD, str(points)], cwd=ROOT,
                                 capture_output=True, text=True, check=True)  # fmt: skip
            rss = json.loads(out.stdout.strip().splitlines()[-1])["max_rss_kb"] / 1024
            print(f"  client max RSS, {points}-point sweep on local:2: {rss:.0f} MB")
    print(f"load average before {load_before[0]:.2f}, after {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
