"""Sweep scaling: 64 lockstep ``paper-static`` points, serial and on each executor.

Each arm runs in a fresh process of its own, interleaved over ``--repeats`` (a process
that has run a Dask cluster runs the same points ~30 % slower afterwards, so no arm
shares one):

* ``serial``: ``run_point`` for each point, one after another, after one warm-up point
  (the floor a sweep's machinery is measured against);
* ``2 processes``: the floor, two workers with no executor at all: two fresh
  processes, each running half the points (every other one) as ``serial`` does,
  released together once both have run their warm-up point (their time is the later
  one's). A reference rather than a bound: its halves are fixed where a pool balances
  its points as they go, and it has no start-up; two independent processes on two
  cores already run each point slower than one alone;
* ``local:1`` and ``local:2``: ``run_sweep`` on a process pool, whose start counts;
* ``dask-local:2``: ``run_sweep`` on ``--executor dask-local:2`` (started outside the
  timing, as a long-lived cluster would be; its start-up, which includes each worker's
  imports, is printed on its own, with the speed-up it leaves when counted in);
* ``dask defaults:2``: the same on a LocalCluster as Dask makes it by default (its
  profiler on, workers not warmed): the peer, what a user passing
  ``client.get_executor()`` gets.

Every arm imports what a run needs before its clock starts. Prints each one's median
and range of wall seconds, the speed-up over serial, the per-point overhead, each
2-worker arm's time against the floor's, and the load average before and after.
``--memory`` also runs a 64-point and a 1000-point sweep of 0.2 s points on ``local:2``
in fresh client processes and prints the client's max RSS for each.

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
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

ARMS = ("serial", "2 processes", "local:1", "local:2", "dask-local:2", "dask defaults:2")
FLOOR = "2 processes"
_HALF = "half"  # (one of the floor's two processes)

_MEMORY_CHILD = """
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


def _axes(points: int) -> list[Any]:
    from hil_bench.sweep import parse_vary

    return [parse_vary("seed=" + ",".join(str(i) for i in range(1, points + 1)))]


def _sweep(points: int, out: Path, executor: Any) -> float:
    from hil_bench.sweep import run_sweep

    started = time.perf_counter()
    run_sweep("paper-static", _axes(points), out, overrides=["expect={}"],
              executor=executor, progress=False)  # fmt: skip
    return time.perf_counter() - started


def _serial(points: int, out: Path, half: int | None = None) -> dict[str, float]:
    """``run_point`` for each point (or for every other one, from ``half``) after a
    warm-up point; a half says ``ready`` and waits for a line on stdin before its clock."""
    from hil_bench.sweep import grid, point_overrides, run_point

    axes = _axes(points)
    run_point("paper-static", ["expect={}"], str(out / "warm-up"))
    if half is not None:
        print("ready", flush=True)
        sys.stdin.readline()
    started = time.perf_counter()
    for i, point in enumerate(grid(axes)):
        if half is None or i % 2 == half:
            run_point("paper-static", ["expect={}", *point_overrides(axes, point)],
                      str(out / f"p{i}"))  # fmt: skip
    return {"wall_s": time.perf_counter() - started}


def run_arm(arm: str, points: int, out: Path, half: int | None = None) -> dict[str, float]:
    """One arm in this process: its wall seconds (and a Dask cluster's start-up)."""
    from hil_bench.executors import open_executor, warm

    warm()
    if arm == "serial":
        return _serial(points, out)
    if arm == _HALF:
        return _serial(points, out, half)
    if arm.startswith("local:"):
        started = time.perf_counter()
        with open_executor(arm) as pool:  # the pool's start counts
            _sweep(points, out, pool)
        return {"wall_s": time.perf_counter() - started}
    if arm == "dask-local:2":
        started = time.perf_counter()
        with open_executor(arm) as dask:
            start_s = time.perf_counter() - started
            return {"wall_s": _sweep(points, out, dask), "start_s": start_s}
    from distributed import Client, LocalCluster

    with (
        LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1",
                     dashboard_address=None) as cluster,  # type: ignore[no-untyped-call]
        Client(cluster) as client,  # type: ignore[no-untyped-call]
    ):  # fmt: skip
        return {"wall_s": _sweep(points, out, client.get_executor())}


def _child(arm: str, points: int, out: Path) -> list[str]:
    return [sys.executable, __file__, "--arm", arm, "--points", str(points), "--out", str(out)]


def _in_a_fresh_process(arm: str, points: int, out: Path) -> dict[str, float]:
    if arm == FLOOR:
        return _two_processes(points, out)
    done = subprocess.run(_child(arm, points, out), cwd=ROOT, capture_output=True, text=True,
                          check=True)  # fmt: skip
    result: dict[str, float] = json.loads(done.stdout.strip().splitlines()[-1])
    return result


def _half(points: int, out: Path, half: int) -> subprocess.Popen[str]:
    command = [*_child(_HALF, points, out / f"half{half}"), "--half", str(half)]
    return subprocess.Popen(
        command, cwd=ROOT, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )


def _two_processes(points: int, out: Path) -> dict[str, float]:
    """The floor: two halves in two fresh processes, released together; the later one's
    time. A half that fails stops the other (none is left waiting for its go)."""
    halves = [_half(points, out, k) for k in (0, 1)]
    walls = []
    try:
        for half in halves:
            assert half.stdout is not None
            if half.stdout.readline().strip() != "ready":
                raise SystemExit(f"a floor process did not get ready (exit {half.wait()})")
        for half in halves:
            assert half.stdin is not None
            half.stdin.write("go\n")
            half.stdin.close()
        for half in halves:
            assert half.stdout is not None
            lines = half.stdout.read().strip().splitlines()
            if half.wait() != 0 or not lines:
                raise SystemExit(f"a floor process failed (exit {half.returncode})")
            walls.append(json.loads(lines[-1])["wall_s"])
    finally:
        for half in halves:
            if half.poll() is None:
                half.kill()
            half.wait()
    return {"wall_s": max(walls)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--points", type=int, default=64)
    parser.add_argument("--memory", action="store_true")
    parser.add_argument("--arm", choices=(*ARMS, _HALF), help=argparse.SUPPRESS)  # (a child's)
    parser.add_argument("--half", type=int, choices=(0, 1), help=argparse.SUPPRESS)
    parser.add_argument("--out", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.arm:
        print(json.dumps(run_arm(args.arm, args.points, args.out, args.half)))
        return
    load_before = os.getloadavg()
    times: dict[str, list[float]] = {arm: [] for arm in ARMS}
    dask_start: list[float] = []
    for k in range(args.repeats):
        with tempfile.TemporaryDirectory() as tmp:
            for i, arm in enumerate(ARMS):
                result = _in_a_fresh_process(arm, args.points, Path(tmp) / f"arm{i}")
                times[arm].append(result["wall_s"])
                if "start_s" in result:
                    dask_start.append(result["start_s"])
        print(f"repeat {k + 1}: " + ", ".join(f"{n} {v[-1]:.2f} s" for n, v in times.items()),
              flush=True)  # fmt: skip
    serial = statistics.median(times["serial"])
    print(f"\n{args.points} lockstep paper-static points, {args.repeats} interleaved repeats, "
          "each arm in a fresh process, medians (range):")  # fmt: skip
    floor = statistics.median(times[FLOOR])
    for name, values in times.items():
        median = statistics.median(values)
        two = name.endswith(":2") or name == FLOOR
        overhead_ms = (median - serial / (2 if two else 1)) / args.points * 1e3
        against_floor = f"  {median / floor:4.2f} x the floor's time" if two else ""
        print(
            f"  {name:15s} {median:6.2f} s ({min(values):.2f}-{max(values):.2f})  "
            f"speed-up {serial / median:4.2f} x  overhead {overhead_ms:+.1f} ms/point "
            f"(over serial / workers){against_floor}"
        )
    dask_with_start = statistics.median(
        t + s for t, s in zip(times["dask-local:2"], dask_start, strict=True)
    )
    print(
        f"  (dask-local:2's start-up, median, not in its time: {statistics.median(dask_start):.2f}"
        f" s; counted in: {dask_with_start:.2f} s, speed-up {serial / dask_with_start:4.2f} x)"
    )
    if args.memory:
        for points in (64, 1000):
            out = subprocess.run([sys.executable, "-c", _MEMORY_CHILD, str(points)], cwd=ROOT,
                                 capture_output=True, text=True, check=True)  # fmt: skip
            rss = json.loads(out.stdout.strip().splitlines()[-1])["max_rss_kb"] / 1024
            print(f"  client max RSS, {points}-point sweep on local:2: {rss:.0f} MB")
    print(f"load average before {load_before[0]:.2f}, after {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
