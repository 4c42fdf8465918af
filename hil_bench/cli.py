"""The ``hil-bench`` command line: argument parsing only; the work is in the library."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

from hil_bench import __version__
from hil_bench.errors import HilBenchError


def _cmd_presets(args: argparse.Namespace) -> int:
    from hil_bench.adrc import load_presets

    library = load_presets(args.file)
    for name, params in sorted(library.controllers.items()):
        print(f"{name}: {library.descriptions.get(name, '')}")
        for axis in ("x", "y"):
            values = getattr(params, axis).to_dict()
            text = ", ".join(f"{k}={v}" for k, v in values.items() if v is not None)
            print(f"  {axis}: {text}")
    return 0


def _cmd_period(args: argparse.Namespace) -> int:
    from hil_bench.adrc import load_presets
    from hil_bench.adrc.stability import assess_period, longest_period_s

    params = load_presets(args.file).controller(args.preset)
    j_true = ((args.j11, args.j12), (args.j21, args.j22))
    stable = longest_period_s(params, j_true, non_alternating=False)
    smooth = longest_period_s(params, j_true)
    print(f"preset {args.preset} on a plant with J = {j_true} px/mm (linearised in the fal bands):")
    print(
        f"  stable for h below {stable * 1e3:.1f} ms; non-alternating below {smooth * 1e3:.1f} ms"
    )
    if args.h is not None:
        result = assess_period(params, args.h, j_true)
        verdict = (
            "non-alternating"
            if result.non_alternating
            else ("stable but alternating" if result.stable else "UNSTABLE")
        )
        print(
            f"  h = {args.h * 1e3:.1f} ms: spectral radius {result.spectral_radius:.4f}, "
            f"min real part {result.min_real_part:+.4f} -> {verdict}"
        )
    return 0


def _cmd_ideal(args: argparse.Namespace) -> int:
    import tempfile
    from pathlib import Path

    from hil_bench.runner.ideal import IdealSetup, run_ideal

    setup = IdealSetup(
        preset=args.preset,
        presets_file=args.file,
        period_s=args.period_s,
        duration_s=args.duration_s,
        start_px=(args.start[0], args.start[1]),
        target_px=(args.target[0], args.target[1]),
        threshold_px=args.threshold_px,
        j_px_per_mm=((args.j11, args.j12), (args.j21, args.j22)),
        noise_px_s=args.noise_px_s,
        seed=args.seed,
    )
    with tempfile.TemporaryDirectory() as tmp:
        result = run_ideal(setup, Path(args.out) if args.out else Path(tmp))
    s = result.summary
    final = "n/a" if s.final_error_px is None else f"{s.final_error_px:.3f}"
    tail = "n/a" if s.mean_error_tail_px is None else f"{s.mean_error_tail_px:.3f}"
    print(
        f"ideal plant p' = J u + w, J = {setup.j_px_per_mm}, preset {setup.preset}, "
        f"h = {setup.period_s} s (loopback driver, lockstep)"
    )
    print(
        f"  hand {setup.start_px} -> target {setup.target_px} over {setup.duration_s} s "
        f"({s.samples} samples)"
    )
    print(f"  samples to {setup.threshold_px} px: {s.samples_to_threshold}")
    print(f"  final error {final} px; mean error over the last {s.tail_s:g} s {tail} px")
    return 0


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
    import time
    from pathlib import Path

    from hil_bench.runner import run_scenario
    from hil_bench.scenarios import load_scenario
    from hil_bench.telemetry import format_summary, read_run_log
    from hil_bench.telemetry.timing_report import (
        format_timing_report,
        timing_report,
        write_timing_report,
    )

    scenario, path = load_scenario(args.scenario, _run_overrides(args))
    out = (
        Path(args.out)
        if args.out
        else Path("runs") / scenario.name / time.strftime("%Y%m%d-%H%M%S")
    )
    driver_options = {"gui": True} if args.gui else None
    result = run_scenario(
        scenario,
        out,
        base_dir=path.parent,
        figures=not args.no_figures,
        progress=not args.no_progress,
        driver_options=driver_options,
    )
    print(
        f"{scenario.name}: {scenario.run.mode} mode, {scenario.run.time_mode}, "
        f"driver {scenario.run.driver}, seed {scenario.run.seed}; "
        f"ended by {result.reason} after {result.wall_s:.2f} s"
    )
    print(format_summary(result.summary))
    print(f"log: {result.log_path}")
    if result.figures:
        print(f"figures: {', '.join(p.name for p in result.figures)} in {result.out_dir}")
    if args.command == "timing":
        report = timing_report(
            read_run_log(result.log_path), scenario.controller.period_s, result.counts
        )
        print(format_timing_report(report))
        written = write_timing_report(report, result.out_dir, plot=not args.no_figures)
        print(f"timing report: {', '.join(str(p) for p in written)}")
    return 130 if result.reason == "interrupted" else 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    from hil_bench.scenarios import load_scenario
    from hil_bench.sweep import QUALITY_COLUMNS, parse_vary, run_sweep

    axes = [parse_vary(text) for text in args.vary]
    load_scenario(args.scenario, list(args.set))  # refuse a bad scenario before any run
    out = Path(args.out) if args.out else Path("runs") / "sweeps" / time.strftime("%Y%m%d-%H%M%S")
    rows = run_sweep(
        args.scenario, axes, out, overrides=args.set, jobs=args.jobs, progress=not args.no_progress
    )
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
    print(f"table: {out / 'sweep.csv'}; plot: {out / 'sweep.png'}")
    return 0


def _cmd_plant(args: argparse.Namespace) -> int:
    import signal
    import threading

    from hil_bench.scenarios import load_scenario
    from hil_bench.scenarios.plant import plant_core_from_scenario, service_config_from_scenario

    scenario, path = load_scenario(args.scenario, list(args.set))
    service = service_config_from_scenario(
        scenario,
        servo_rate_hz=args.servo_rate_hz,
        watchdog_ms=args.watchdog_ms,
        max_accel_mm_s2=args.max_accel_mm_s2,
    )
    core = plant_core_from_scenario(scenario, path.parent, service)
    servo_period_s = service.servo_period_s
    watchdog_s = service.watchdog_s
    stop = threading.Event()

    def on_signal(signum: int, frame: object) -> None:
        stop.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)

    def announce(text: str) -> None:
        print(text, flush=True)

    announce(
        f"hil-bench plant: scenario {scenario.name} ({scenario.plant.robot}, camera "
        f"{scenario.plant.camera}), servo {servo_period_s * 1e3:.1f} ms, watchdog "
        f"{(watchdog_s or 3 * servo_period_s) * 1e3:.0f} ms"
    )
    try:
        if args.transport == "socket":
            from drivers.socket.server import serve_socket

            serve_socket(
                core,
                host=args.host,
                port=args.port,
                allow_remote=args.allow_remote,
                announce=announce,
                stop=stop,
                camera_port=args.camera_port,
                camera_rate_hz=args.camera_rate_hz,
                camera_encoding=args.camera_encoding,
            )
        else:
            from drivers.can.node import serve_can

            serve_can(
                core,
                interface=args.can_interface,
                channel=args.can_channel,
                bitrate=args.bitrate,
                log_path=args.can_log,
                announce=announce,
                stop=stop,
            )
    finally:
        core.close()
    announce("hil-bench plant: stopped")
    return 0


def _add_plant_jacobian(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--j11", type=float, default=0.47, help="true J11, px/mm")
    parser.add_argument("--j12", type=float, default=0.1, help="true J12, px/mm")
    parser.add_argument("--j21", type=float, default=0.1, help="true J21, px/mm")
    parser.add_argument("--j22", type=float, default=0.47, help="true J22, px/mm")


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
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="override a scenario field, e.g. controller.period_s=0.01",
    )
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``hil-bench``."""
    parser = argparse.ArgumentParser(
        prog="hil-bench",
        description="A PyBullet hardware-in-the-loop testbench for calibration-free eye-hand "
        "coordination with an ADRC. See docs/commands.md.",
    )
    parser.add_argument("--version", action="version", version=f"hil-bench {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run a scenario (default paper-static on the sim driver)")
    _add_run_options(run)
    run.set_defaults(func=_cmd_run)

    timing = sub.add_parser("timing", help="run a scenario and print and write its timing report")
    _add_run_options(timing)
    timing.set_defaults(func=_cmd_run)

    sweep = sub.add_parser("sweep", help="run a scenario over a grid of field values, in parallel")
    sweep.add_argument("scenario", help="a shipped scenario name or a .toml file")
    sweep.add_argument(
        "--vary",
        action="append",
        required=True,
        metavar="FIELD=V1,V2,...",
        help="a field (or alias: latency, jitter, drop, period, noise, j_hat) "
        "and its values, e.g. latency=0,20,40,80ms; repeat for a grid",
    )
    sweep.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="override a scenario field at every point",
    )
    sweep.add_argument("--out", help="output folder (default runs/sweeps/TIMESTAMP)")
    sweep.add_argument("--jobs", type=int, help="worker processes (default: the cores)")
    sweep.add_argument("--no-progress", action="store_true", help="no progress bar")
    sweep.set_defaults(func=_cmd_sweep)

    plant = sub.add_parser("plant", help="run the plant as a server (socket or CAN)")
    plant.add_argument("--transport", choices=("socket", "can"), default="socket")
    plant.add_argument(
        "--scenario", default="paper-static", help="the scenario whose plant half the server runs"
    )
    plant.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="override a scenario field",
    )
    plant.add_argument("--host", default="127.0.0.1", help="socket: address to listen on")
    plant.add_argument("--port", type=int, default=0, help="socket: port (0 picks a free one)")
    plant.add_argument(
        "--allow-remote",
        action="store_true",
        help="socket: allow listening on an address other than loopback",
    )
    plant.add_argument(
        "--camera-port",
        type=int,
        help="socket: also stream the camera's rendered frames on this port "
        "(0 picks a free one; default: no stream, features in STATE)",
    )
    plant.add_argument(
        "--camera-rate-hz",
        type=float,
        help="socket: real-time camera frame rate (default: every servo cycle)",
    )
    plant.add_argument(
        "--camera-encoding",
        choices=("raw", "png"),
        default="raw",
        help="socket: camera stream payload (default raw RGB)",
    )
    plant.add_argument(
        "--servo-rate-hz",
        type=float,
        help="servo cycle rate (default the scenario's, 62.5 Hz = 16 ms)",
    )
    plant.add_argument("--watchdog-ms", type=float, help="watchdog time (default 3 cycles)")
    plant.add_argument(
        "--max-accel-mm-s2",
        type=float,
        default=10_000.0,
        help="acceleration limit of the hand, mm/s^2",
    )
    plant.add_argument(
        "--can-interface",
        default="remote",
        help="CAN: python-can interface (remote, virtual, socketcan, ...)",
    )
    plant.add_argument(
        "--can-channel",
        default="ws://127.0.0.1:54701",
        help="CAN: channel (a can_remote URL, vcan0, can0, ...)",
    )
    plant.add_argument("--bitrate", type=int, default=500_000, help="CAN: bitrate, bit/s")
    plant.add_argument("--can-log", help="CAN: record the bus traffic to this .blf or .asc file")
    plant.set_defaults(func=_cmd_plant)

    scenarios = sub.add_parser("scenarios", help="list the shipped scenarios")
    scenarios.set_defaults(func=_cmd_scenarios)

    presets = sub.add_parser("presets", help="list the ADRC parameter presets")
    presets.add_argument("--file", help="a user preset file (TOML) to add")
    presets.set_defaults(func=_cmd_presets)

    period = sub.add_parser("period", help="discrete stability of a preset at sampling periods")
    period.add_argument("preset", nargs="?", default="table1")
    period.add_argument("--h", type=float, help="a period to assess, s")
    period.add_argument("--file", help="a user preset file (TOML) to add")
    _add_plant_jacobian(period)
    period.set_defaults(func=_cmd_period)

    ideal = sub.add_parser("ideal", help="run the ADRC on the ideal plant p' = J u + w")
    ideal.add_argument("preset", nargs="?", default="table1")
    ideal.add_argument("--period-s", type=float, default=0.02)
    ideal.add_argument("--duration-s", type=float, default=12.0)
    ideal.add_argument("--start", type=float, nargs=2, default=(0.0, 0.0), metavar=("X", "Y"))
    ideal.add_argument("--target", type=float, nargs=2, default=(200.0, -100.0), metavar=("X", "Y"))
    ideal.add_argument("--threshold-px", type=float, default=10.0)
    ideal.add_argument("--noise-px-s", type=float, default=5.0, help="disturbance clip, px/s")
    ideal.add_argument("--seed", type=int, default=1)
    ideal.add_argument("--file", help="a user preset file (TOML) to add")
    ideal.add_argument("--out", help="keep the run log in this folder (default: not kept)")
    _add_plant_jacobian(ideal)
    ideal.set_defaults(func=_cmd_ideal)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``hil-bench`` console script."""
    args = build_parser().parse_args(argv)
    try:
        code: int = args.func(args)
    except HilBenchError as exc:
        print(f"hil-bench: error: {exc}", file=sys.stderr)
        return 2
    return code


if __name__ == "__main__":
    raise SystemExit(main())
