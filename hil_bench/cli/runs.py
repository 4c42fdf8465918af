"""Scenario runs: ``hil-bench run``, ``timing``, ``sweep`` and ``scenarios``."""

from __future__ import annotations

import argparse
import json
from typing import TYPE_CHECKING

from . import view
from .options import add_executor_option, add_set_option

if TYPE_CHECKING:
    from .options import Subcommands

__all__ = ["add_run", "add_scenarios", "add_summarize", "add_sweep", "add_timing"]


def _cmd_scenarios(args: argparse.Namespace) -> int:
    from hil_bench.scenarios import list_shipped

    for name, description in list_shipped().items():
        print(f"{name:20s} {description}")
    return 0


def _run_overrides(args: argparse.Namespace) -> list[str]:
    overrides = list(args.set)
    if args.driver is not None:
        overrides.append(f"run.driver={json.dumps(args.driver)}")
    if args.time_mode is not None:
        overrides.append(f'run.time_mode="{args.time_mode}"')
    if args.mode is not None:
        overrides.append(f'run.mode="{args.mode}"')
    if args.seed is not None:
        overrides.append(f"run.seed={args.seed}")
    return overrides


def _cmd_run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from hil_bench.runner import run_scenario
    from hil_bench.scenarios import load_scenario
    from hil_bench.telemetry import format_summary
    from hil_bench.telemetry.timing_report import (
        format_timing_report,
        timing_report,
        write_timing_report,
    )
    from hil_bench.telemetry.verdicts import format_verdicts

    scenario, path = load_scenario(args.scenario, _run_overrides(args))
    default_parent = None if args.out else Path("runs") / scenario.name
    recorder = view.run_recorder(args, scenario)  # refused here, before any run
    try:
        result = run_scenario(
            scenario,
            args.out,
            new_folder_in=default_parent,
            base_dir=path.parent,
            figures=not args.no_figures,
            progress=not args.no_progress,
            driver_options=view.driver_options(args, scenario),
            recorder=recorder,
        )
    except BaseException:
        view.finish_recorder(recorder, None)
        raise
    print(
        f"{scenario.name}: {result.camera_mode or scenario.run.mode}, {scenario.run.time_mode}, "
        f"driver {scenario.run.driver}, seed {scenario.run.seed}; "
        f"ended by {result.reason} after {result.wall_s:.2f} s"
    )
    if result.stop is not None:
        print(f"stopped by the supervisor: {result.stop.reason}: {result.stop.message}")
    print(format_summary(result.summary))
    if result.verdicts:
        print(format_verdicts(result.verdicts))
    print(f"log: {result.log_path}")
    if result.figures:
        print(f"figures: {', '.join(p.name for p in result.figures)} in {result.out_dir}")
    if args.command == "timing":
        report = timing_report(
            result.columns,
            scenario.controller.period_s,
            result.counts,
        )
        print(format_timing_report(report))
        written = write_timing_report(report, result.out_dir, plot=not args.no_figures)
        print(f"timing report: {', '.join(str(p) for p in written)}")
    if not view.finish_recorder(recorder, result.out_dir):
        return max(result.exit_code, 2)
    return result.exit_code


def _cmd_sweep(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    from hil_bench.errors import ConfigError
    from hil_bench.executors import open_executor
    from hil_bench.scenarios import load_scenario
    from hil_bench.sweep import (
        QUALITY_COLUMNS,
        RESULTS_FILENAME,
        Axis,
        parse_vary,
        read_results,
        report_sweep,
        run_sweep,
    )

    if args.report:
        rows = report_sweep(args.report)
        print(f"{len(rows)} points; table: {Path(args.report) / 'sweep.csv'}")
        return 0
    scenario, overrides = args.scenario, list(args.set)
    axes = [parse_vary(text) for text in args.vary or []]
    if args.resume:
        meta, _ = read_results(args.resume)
        scenario = scenario or meta["scenario"]
        axes = axes or [
            Axis(a["name"], tuple(a["fields"]), tuple(a["values"])) for a in meta["axes"]
        ]
        overrides = overrides or list(meta["overrides"])
        out = Path(args.resume)
    else:
        if not scenario or not axes:
            raise ConfigError("sweep: give a scenario and at least one --vary (or --resume DIR)")
        out = (
            Path(args.out) if args.out else Path("runs") / "sweeps" / time.strftime("%Y%m%d-%H%M%S")
        )
    load_scenario(scenario, overrides)  # refuse a bad scenario before any run
    try:
        with open_executor(args.executor, args.jobs) as executor:
            rows = run_sweep(
                scenario,
                axes,
                out,
                overrides=overrides,
                executor=executor,
                progress=not args.no_progress,
                resume=bool(args.resume),
            )
    except KeyboardInterrupt:
        print(f"interrupted: the points done are in {out / RESULTS_FILENAME}; --resume {out}")
        return 130
    _, all_rows = read_results(out)
    failed = [r for r in all_rows if r["status"] != "ok"]
    names = [a.name for a in axes]
    shown = [
        c
        for c in QUALITY_COLUMNS
        if c in ("samples_to_threshold", "settled", "rms_error_px", "iae_px_s", "peak_control_mm_s")
    ]
    print("  ".join(f"{c:>20s}" for c in [*names, *shown]))
    for row in rows:
        cells = [str(row[n]) for n in names]
        cells += [
            "n/a"
            if row.get(c) is None
            else (f"{row[c]:.3f}" if isinstance(row[c], float) else str(row[c]))
            for c in shown
        ]
        print("  ".join(f"{c:>20s}" for c in cells))
    for r in failed:
        print(f"point {r['point']} failed: {r['error']}")
    print(
        f"table: {out / 'sweep.csv'}; plot: {out / 'sweep.png'}; "
        f"every point: {out / RESULTS_FILENAME}"
    )
    return 1 if failed else 0


def _add_run_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "scenario",
        nargs="?",
        default="paper-static",
        help="a shipped scenario name or a .toml file",
    )
    parser.add_argument("--driver", help="driver name or URI (sim, socket://HOST:PORT, ...)")
    parser.add_argument(
        "--realtime",
        dest="time_mode",
        action="store_const",
        const="realtime",
        help="pace the loop with the wall clock",
    )
    parser.add_argument(
        "--lockstep",
        dest="time_mode",
        action="store_const",
        const="lockstep",
        help="advance the plant exactly one period per tick (default)",
    )
    parser.add_argument(
        "--render",
        dest="mode",
        action="store_const",
        const="rendered",
        help="render frames and detect the markers with OpenCV",
    )
    parser.add_argument(
        "--analytic",
        dest="mode",
        action="store_const",
        const="analytic",
        help="project the markers through the camera model (default)",
    )
    parser.add_argument("--seed", type=int, help="seed of the noise")
    parser.add_argument("--out", help="output folder (default runs/NAME/TIMESTAMP)")
    parser.add_argument("--gui", action="store_true", help="PyBullet's GUI (needs a display)")
    view.add_record_options(parser)
    add_set_option(parser, "override a scenario field, e.g. controller.period_s=0.01")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def add_run(sub: Subcommands) -> None:
    """``hil-bench run``."""
    run = sub.add_parser("run", help="run a scenario (default paper-static on the sim driver)")
    _add_run_options(run)
    run.set_defaults(func=_cmd_run)


def add_timing(sub: Subcommands) -> None:
    """``hil-bench timing``: a run, then its timing report."""
    timing = sub.add_parser("timing", help="run a scenario and print and write its timing report")
    _add_run_options(timing)
    timing.set_defaults(func=_cmd_run)


def add_sweep(sub: Subcommands) -> None:
    """``hil-bench sweep``."""
    sweep = sub.add_parser("sweep", help="run a scenario over a grid of field values, in parallel")
    sweep.add_argument("scenario", nargs="?", help="a shipped scenario name or a .toml file")
    sweep.add_argument(
        "--vary",
        action="append",
        metavar="FIELD=V1,V2,...",
        help="a field (or alias: latency, jitter, drop, period, noise, j_hat) "
        "and its values, e.g. latency=0,20,40,80ms; repeat for a grid",
    )
    add_set_option(sweep, "override a scenario field at every point")
    sweep.add_argument("--out", help="output folder (default runs/sweeps/TIMESTAMP)")
    sweep.add_argument("--jobs", type=int, help="worker processes (default: the cores)")
    add_executor_option(sweep)
    sweep.add_argument(
        "--resume", metavar="DIR", help="continue the sweep in DIR, skipping its points done"
    )
    sweep.add_argument(
        "--report", metavar="DIR", help="rebuild DIR's sweep.csv and sweep.png from its results"
    )
    sweep.add_argument("--no-progress", action="store_true", help="no progress bar")
    sweep.set_defaults(func=_cmd_sweep)


def add_scenarios(sub: Subcommands) -> None:
    """``hil-bench scenarios``."""
    scenarios = sub.add_parser("scenarios", help="list the shipped scenarios")
    scenarios.set_defaults(func=_cmd_scenarios)


def _cmd_summarize(args: argparse.Namespace) -> int:
    from hil_bench.runner.summarize import summarize_run_dir
    from hil_bench.telemetry import format_summary
    from hil_bench.telemetry.verdicts import format_verdicts

    result = summarize_run_dir(args.run_dir, figures=not args.no_figures)
    print(f"{result.out_dir}: ended by {result.reason}")
    print(format_summary(result.summary))
    if result.verdicts:
        print(format_verdicts(result.verdicts))
    if result.figures:
        print(f"figures: {', '.join(p.name for p in result.figures)} in {result.out_dir}")
    return result.exit_code


def add_summarize(sub: Subcommands) -> None:
    """``hil-bench summarize RUN_DIR``."""
    summarize = sub.add_parser(
        "summarize", help="rebuild a run's summary, verdicts and figures from its log"
    )
    summarize.add_argument("run_dir", help="a run's output folder (run.csv and meta.json)")
    summarize.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    summarize.set_defaults(func=_cmd_summarize)
