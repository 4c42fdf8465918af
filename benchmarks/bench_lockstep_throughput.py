"""Lockstep throughput of ``paper-static`` as a multiple of real time.

Runs the whole controller process (sim driver, loop, ADRC, run log; no figures)
on ``paper-static`` in lockstep, analytic (with the default kinematic plant
dynamics and with PyBullet's physics stepped) and rendered (robot drawn, and
markers only), several times each, interleaved, and prints for each mode the median of
``simulated seconds / wall seconds`` (wall time of the run from driver start to
the last log row) with the per-tick median.

    .venv/bin/python benchmarks/bench_lockstep_throughput.py [--repeats N] [--duration-s S]

Targets (issue 4): analytic at least 200x real time, rendered at least 2x.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
from pathlib import Path

from hil_bench.runner import run_scenario
from hil_bench.scenarios import load_scenario

MODES = {
    "analytic": ["run.mode=analytic"],
    "analytic, physics": ["run.mode=analytic", "plant.dynamics=physics"],
    "rendered (robot drawn)": ["run.mode=rendered"],
    "rendered (markers only)": ["run.mode=rendered", "plant.render_robot=false"],
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--duration-s", type=float, default=12.0, help="simulated seconds")
    args = parser.parse_args()
    load_before = os.getloadavg()
    ratios: dict[str, list[float]] = {m: [] for m in MODES}
    ticks_ms: dict[str, list[float]] = {m: [] for m in MODES}
    with tempfile.TemporaryDirectory() as tmp:
        for repeat in range(args.repeats):
            for mode, overrides in MODES.items():
                scenario, path = load_scenario(
                    "paper-static", [*overrides, f"run.duration_s={args.duration_s}"]
                )
                out = Path(tmp) / f"{repeat}-{len(ratios[mode])}-{mode.split()[0]}"
                result = run_scenario(scenario, out, base_dir=path.parent, figures=False)
                sim_s = args.duration_s
                ratios[mode].append(sim_s / result.wall_s)
                ticks = round(sim_s / scenario.controller.period_s)
                ticks_ms[mode].append(result.wall_s / ticks * 1e3)
    print(
        f"paper-static, lockstep, {args.duration_s} s simulated at h = 20 ms, "
        f"{args.repeats} interleaved repeats; medians:"
    )
    for mode in MODES:
        print(
            f"  {mode:26s} {statistics.median(ratios[mode]):8.1f} x real time   "
            f"({statistics.median(ticks_ms[mode]):.3f} ms per tick; repeats "
            f"{min(ratios[mode]):.1f}..{max(ratios[mode]):.1f} x)"
        )
    print(f"load average before the run: {' '.join(f'{v:.2f}' for v in load_before)}")
    print("targets: analytic >= 200 x, rendered >= 2 x")


if __name__ == "__main__":
    main()
