"""The timing measurement's own cost per sample, and the sweep's parallel speed-up.

1. Overhead per sample. The whole controller process is run on ``paper-static``
   against the ``loopback`` double (so the plant costs almost nothing and the
   instrumentation is what is left), in lockstep:
   (a) with everything: stage clock readings and timing record in the loop, the
   per-tick row with the latency/lost-command bookkeeping, the CSV row flushed;
   (b) the same loop with the row and the log left out (no ``on_tick``) — the
   loop's own stage clock readings stay in both, so they are not in the difference;
   interleaved, medians over repeats. The difference per tick, and the one-off
   report (percentiles, histograms, JSON) spread over the samples, are printed as
   a share of a 20 ms period. Target: under 2 %.
2. Sweep speed-up: ``run_sweep`` over the same grid with 1 worker and with 2,
   interleaved; wall times and their ratio.

    .venv/bin/python benchmarks/bench_timing_overhead.py [--repeats N] [--points N]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from drivers.registry import default_registry
from hil_bench.controllers.adrc_law import AdrcLaw
from hil_bench.runner import EyeHandController, run_scenario
from hil_bench.runner.drivers import driver_context
from hil_bench.runner.run import controller_params, scenario_pairing
from hil_bench.runtime.loop import FixedPeriodLoop
from hil_bench.runtime.timing import TimeMode
from hil_bench.scenarios import load_scenario
from hil_bench.sweep import parse_vary, run_sweep
from hil_bench.telemetry.timing_report import timing_report, write_timing_report

PERIOD_S = 0.02


def _bare_loop_s(ticks: int) -> float:
    scenario, _ = load_scenario(
        "paper-static", ["run.driver=loopback", 'controller.pairing="preset"']
    )
    controller = EyeHandController(
        AdrcLaw(controller_params(scenario), PERIOD_S), PERIOD_S, scenario_pairing(scenario)
    )
    driver = default_registry().create("loopback", driver_context(scenario))
    with driver:
        loop = FixedPeriodLoop(
            driver, controller.control, period_s=PERIOD_S, mode=TimeMode.LOCKSTEP, max_ticks=ticks
        )
        started = time.perf_counter()
        loop.run()
        return time.perf_counter() - started


def _full_run_s(ticks: int, out: Path) -> tuple[float, float]:
    scenario, _ = load_scenario(
        "paper-static",
        [
            "run.driver=loopback",
            'controller.pairing="preset"',
            f"run.duration_s={ticks * PERIOD_S}",
        ],
    )
    result = run_scenario(scenario, out, figures=False)
    started = time.perf_counter()
    report = timing_report(result.columns, PERIOD_S, result.counts)
    write_timing_report(report, out, plot=False)
    return result.wall_s, time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--ticks", type=int, default=3000)
    parser.add_argument("--points", type=int, default=6, help="sweep grid points")
    args = parser.parse_args()
    bare, full, report = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeats):
            bare.append(_bare_loop_s(args.ticks))
            full_s, report_s = _full_run_s(args.ticks, Path(tmp) / f"full-{k}")
            full.append(full_s)
            report.append(report_s)
        per_tick_us = (statistics.median(full) - statistics.median(bare)) / args.ticks * 1e6
        report_us = statistics.median(report) / args.ticks * 1e6
        share = (per_tick_us + report_us) / (PERIOD_S * 1e6) * 100.0
        print(
            f"overhead per sample ({args.ticks} ticks, {args.repeats} interleaved repeats, "
            f"medians, loopback driver):"
        )
        print(
            f"  bare loop {statistics.median(bare) / args.ticks * 1e6:.1f} us/tick, with "
            f"row + log + bookkeeping {statistics.median(full) / args.ticks * 1e6:.1f} us/tick"
        )
        print(
            f"  difference {per_tick_us:.1f} us/tick; the report itself {report_us:.2f} "
            f"us/sample; total {share:.3f} % of a 20 ms period (target < 2 %)"
        )

        values = ",".join(str(20 * i) for i in range(args.points))
        axes = [parse_vary(f"latency={values}ms")]
        one, two = [], []
        for k in range(2):
            for jobs, store in ((1, one), (2, two)):
                started = time.perf_counter()
                run_sweep(
                    "paper-static", axes, Path(tmp) / f"sweep-{jobs}-{k}", jobs=jobs, progress=False
                )
                store.append(time.perf_counter() - started)
        t1, t2 = statistics.median(one), statistics.median(two)
        print(
            f"sweep of {args.points} paper-static runs (sim driver, lockstep), 2 interleaved "
            f"repeats, medians: 1 worker {t1:.2f} s, 2 workers {t2:.2f} s, "
            f"speed-up {t1 / t2:.2f} x"
        )


if __name__ == "__main__":
    main()
