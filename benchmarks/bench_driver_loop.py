"""The full real-time controller loop at 50 Hz over each driver: period p99, overruns, latency.

Runs ``paper-static`` in real time (h = 20 ms) through the whole controller
process (``run_scenario``: loop, ADRC, run log) over the in-process ``sim``
driver, over the socket to a ``hil-bench plant`` subprocess, and over CAN via
python-can-remote (a ``can_remote`` server and a ``hil-bench plant --transport
can`` node, both subprocesses), one after the other in one run, and prints for
each: the loop's actual period p50/p99/max, |period error| p99 and max,
overruns, and the driver's command-to-application latency p50/p99.

    .venv/bin/python benchmarks/bench_driver_loop.py [--duration-s 20]

Target (issue 5): the loop holds 50 Hz with no overruns over every driver.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
from _servers import can_plant, can_remote_server, socket_plant

from hil_bench.runner import run_scenario
from hil_bench.scenarios import load_scenario
from hil_bench.telemetry import read_run_log


def _run(driver: str, duration_s: float, out: Path) -> str:
    scenario, path = load_scenario(
        "paper-static",
        [f'run.driver="{driver}"', "run.time_mode=realtime", f"run.duration_s={duration_s}"],
    )
    result = run_scenario(scenario, out, base_dir=path.parent, figures=False)
    columns = read_run_log(result.log_path)
    period_ms = np.asarray(columns["period_s"], dtype=float) * 1e3
    error_us = np.abs(np.asarray(columns["period_error_s"], dtype=float)) * 1e6
    latency_ms = np.asarray(columns["latency_s"], dtype=float) * 1e3
    period_ms, error_us = period_ms[np.isfinite(period_ms)], error_us[np.isfinite(error_us)]
    overruns = int(np.nansum(np.asarray(columns["overrun"], dtype=float)))
    text = (
        f"period p50/p99/max {np.percentile(period_ms, 50):.3f}/"
        f"{np.percentile(period_ms, 99):.3f}/{period_ms.max():.3f} ms; |period error| "
        f"p99 {np.percentile(error_us, 99):.0f} us, max {error_us.max():.0f} us; "
        f"overruns {overruns}"
    )
    finite = latency_ms[np.isfinite(latency_ms)]
    if finite.size:
        text += (
            f"; command->applied latency p50 {np.percentile(finite, 50):.2f} ms, "
            f"p99 {np.percentile(finite, 99):.2f} ms"
        )
    return text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration-s", type=float, default=20.0)
    args = parser.parse_args()
    print(f"paper-static, real time, h = 20 ms, {args.duration_s} s per driver, this machine:")
    with tempfile.TemporaryDirectory() as tmp:
        print(f"  sim     {_run('sim', args.duration_s, Path(tmp) / 'sim')}")
        with socket_plant() as uri:
            print(f"  socket  {_run(uri, args.duration_s, Path(tmp) / 'socket')}")
        with can_remote_server() as url, can_plant(url):
            print(f"  CAN     {_run(f'can://remote/{url}', args.duration_s, Path(tmp) / 'can')}")


if __name__ == "__main__":
    main()
