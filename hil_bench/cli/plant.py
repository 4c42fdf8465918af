"""The plant as a server: ``hil-bench plant`` (socket or CAN)."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from .options import add_set_option

if TYPE_CHECKING:
    from .options import Subcommands

__all__ = ["add_plant"]


def _seq_start(text: str) -> int:
    """``--vplus-seq-start``: an integer in 0..16777215 (a 24-bit seq)."""
    from drivers.socket.tokens import MAX_SEQ

    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= MAX_SEQ:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer in 0..{MAX_SEQ}")
    return value


def _hold_ms(text: str) -> float:
    """``--vplus-hold-ms``: a hold the dialect accepts, ms (refused before anything starts)."""
    from drivers.socket.dialect import MAX_HOLD_S, VplusDialect

    try:
        value = float(text)
        VplusDialect(hold_s=value / 1e3)  # (its range, checked in one place: a ConfigError)
    except ValueError:  # (ConfigError is one)
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a number of ms in 0..{MAX_HOLD_S * 1e3:g}"
        ) from None
    return value


def _cmd_plant(args: argparse.Namespace) -> int:
    import signal
    import sys
    import threading

    from hil_bench.errors import ConfigError
    from hil_bench.scenarios import load_scenario
    from hil_bench.scenarios.plant import plant_core_from_scenario, service_config_from_scenario
    from hil_bench.scheduling import SchedulingRequest, scheduled

    request = SchedulingRequest(fifo_priority=args.fifo_priority)
    names = {"fifo_priority": "--fifo-priority"}
    with scheduled(request, names):  # refused here, before a recording or a socket is made
        pass
    if args.record is not None:  # refused before anything listens
        from hil_bench.runner.recording import require_record_file, require_rerun

        require_rerun("--record")
        require_record_file(args.record)
    vplus = args.robot_dialect == "vplus"
    if vplus and args.transport != "socket":
        raise ConfigError("--robot-dialect vplus needs --transport socket")
    given = (args.vplus_seq_start, args.vplus_seed, args.vplus_hold_ms)
    if not vplus and any(option is not None for option in given):
        raise ConfigError(
            "--vplus-seq-start, --vplus-seed and --vplus-hold-ms need --robot-dialect vplus"
        )
    scenario, path = load_scenario(args.scenario, list(args.set))
    service = service_config_from_scenario(
        scenario,
        servo_rate_hz=args.servo_rate_hz,
        watchdog_ms=args.watchdog_ms,
        max_accel_mm_s2=args.max_accel_mm_s2,
    )
    core = plant_core_from_scenario(scenario, path.parent, service)
    recorder = None
    if args.record is not None:
        from hil_bench.runner.plant_recording import PlantRecorder
        from hil_bench.runner.recording import RecordingScene

        recorder = PlantRecorder(RecordingScene.of(scenario), args.record)
        core.observer = recorder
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
        f"{scenario.plant.camera_label()}), servo {servo_period_s * 1e3:.1f} ms, watchdog "
        f"{(watchdog_s or 3 * servo_period_s) * 1e3:.0f} ms"
    )
    try:
        with scheduled(request, names) as holding:
            if request.fifo_priority is not None:
                announce(
                    f"hil-bench plant: servo and commands {holding['policy']} at priority "
                    f"{holding['priority']}; the camera's frames normal"
                )
            if args.transport == "socket":
                from drivers.socket.auth import load_token
                from drivers.socket.dialect import HOLD_S, VplusDialect
                from drivers.socket.server import serve_socket

                dialect = (
                    VplusDialect(
                        seq_start=args.vplus_seq_start or 0,
                        seed=args.vplus_seed or 0,
                        hold_s=HOLD_S if args.vplus_hold_ms is None else args.vplus_hold_ms / 1e3,
                    )
                    if vplus
                    else None
                )

                serve_socket(
                    core,
                    host=args.host,
                    port=args.port,
                    allow_remote=args.allow_remote,
                    announce=announce,
                    stop=stop,
                    camera_port=args.camera_port,
                    camera_rate_hz=(
                        args.camera_rate_hz
                        if args.camera_rate_hz is not None
                        else scenario.plant.camera_rate_hz
                    ),
                    camera_encoding=args.camera_encoding,
                    handshake_timeout_s=args.handshake_timeout_s,
                    idle_timeout_s=args.idle_timeout_s,
                    auth_token=load_token(args.auth_token_file),
                    dialect=dialect,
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
        try:
            core.close()
        finally:
            if recorder is not None:
                recorder.close()
    announce("hil-bench plant: stopped")
    if recorder is not None:
        announce(f"recording: {recorder.path} (open it with: rerun {recorder.path})")
        if recorder.failure is not None:
            print(
                f"hil-bench: error: the recording stopped early: {recorder.failure}",
                file=sys.stderr,
            )
            return 2
    return 0


def add_plant(sub: Subcommands) -> None:
    """``hil-bench plant``."""
    plant = sub.add_parser("plant", help="run the plant as a server (socket or CAN)")
    plant.add_argument("--transport", choices=("socket", "can"), default="socket")
    plant.add_argument(
        "--scenario", default="paper-static", help="the scenario whose plant half the server runs"
    )
    add_set_option(plant, "override a scenario field")
    plant.add_argument("--host", default="127.0.0.1", help="socket: address to listen on")
    plant.add_argument("--port", type=int, default=0, help="socket: port (0 picks a free one)")
    plant.add_argument(
        "--allow-remote",
        action="store_true",
        help="socket: allow listening on an address other than loopback",
    )
    plant.add_argument(
        "--auth-token-file",
        help="socket: require controllers to prove this shared secret (HMAC challenge and "
        "response; default $HIL_BENCH_AUTH_TOKEN); needed with --allow-remote",
    )
    plant.add_argument(
        "--handshake-timeout-s",
        type=float,
        default=1.0,
        help="socket: a connection without a valid HELLO by then is closed (default 1 s)",
    )
    plant.add_argument(
        "--idle-timeout-s",
        type=float,
        default=5.0,
        help="socket: a session that sends nothing valid this long is ended (default 5 s)",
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
        help=(
            "socket: real-time camera frame rate (default: the scenario's "
            "plant.camera_rate_hz, else every servo cycle)"
        ),
    )
    plant.add_argument(
        "--camera-encoding",
        choices=("raw", "png"),
        default="raw",
        help="socket: camera stream payload (default raw RGB)",
    )
    plant.add_argument(
        "--fifo-priority",
        type=int,
        choices=range(1, 100),
        metavar="1..99",
        help="run the servo cycle and the command handlers SCHED_FIFO at this priority, as a "
        "robot controller's real-time tasks run (Linux; root, CAP_SYS_NICE or an rtprio "
        "limit); the camera's rendering and sending stay normal (default: normal scheduling)",
    )
    plant.add_argument(
        "--robot-dialect",
        choices=("plain", "vplus"),
        default="plain",
        help="socket: 'vplus' sends as a V+ robot controller would (float32 numbers, 24-bit "
        "seqs, CR LF, lines in fragments) and reads requests as one V+ string (at most "
        "128 bytes with the LF), to check a controller before a real cell (default plain)",
    )
    plant.add_argument(
        "--vplus-seq-start",
        type=_seq_start,
        help="vplus: the server's first message seq, 0..16777215 (16777000 crosses the "
        "24-bit wrap within seconds; default 0)",
    )
    plant.add_argument(
        "--vplus-seed",
        type=int,
        help="vplus: seeds where lines are cut and which pushes are held back (default 0; "
        "in real time the pieces also depend on timing)",
    )
    plant.add_argument(
        "--vplus-hold-ms",
        type=_hold_ms,
        help="vplus: longest a held-back push waits for the next line before it is sent "
        "alone, 0..1000 ms (default 2: a LAN's Nagle wait; 40 or more: a robot whose TCP "
        "stack also delays its ACKs)",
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
    plant.add_argument(
        "--record",
        metavar="FILE.rrd",
        help="write a rerun recording of what the plant did (state reports, commands, the "
        "robot, events) on its plant-time timeline; needs the view extra (docs/viewing.md)",
    )
    plant.set_defaults(func=_cmd_plant)
