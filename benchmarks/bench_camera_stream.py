"""Cost per frame over the camera stream: render + encode + send + receive + decode.

Builds ``paper-static``'s plant (the ``workcell`` camera, 582 x 512 px), a
:class:`FrameStreamServer` and a :class:`FrameStreamSource` on loopback in this
process (the source's reader thread receives and decodes), and for ``--n``
frames per encoding measures on the monotonic clock:

* ``whole`` -- the same frame rendered whole (``Renderer(windowed=False)``: the peer);
* ``render`` -- ``plant.render_frame()`` (PyBullet TinyRenderer, the windows that hold
  shapes);
* ``encode`` -- ``encode_frame`` (header + raw bytes, or cv2.imencode PNG);
* ``deliver`` -- ``publish`` called (encode + send) -> the frame handed out by
  ``read_at`` (send + receive + decode, the reader thread's wake-up);
* ``total`` -- render start -> frame handed out (what one lockstep step pays).

    .venv/bin/python benchmarks/bench_camera_stream.py             # raw and png, 200 frames
    .venv/bin/python benchmarks/bench_camera_stream.py --n 50 --encodings png

``--realtime`` instead runs the whole controller in real time at 50 Hz on
``paper-static`` (``--duration-s``, default 60 s) against a ``hil-bench plant``
subprocess, once without a camera stream (the baseline: the plant's features) and
once per stream rate and encoding (``--rates``, default 25 and 60 Hz), and prints for
each: overruns, the loop's p99 |period error|, VEL -> ACK p99 (the send stage), the
frames used and their rate, the frame age at use p50 / p99, and the load average.
Targets (issue 17): zero overruns; period error p99 no worse than the baseline's
(to within ``PERIOD_RESOLUTION_US``: a loop that spins to its deadline reads 0-2 us
late, and 1 us against 0 us is not worse);
VEL -> ACK p99 within 1.2 x the baseline's; frame age p99 <= one frame period + 5 ms.

    .venv/bin/python benchmarks/bench_camera_stream.py --realtime [--duration-s 60] [--fifo 40]

Not a test: the figures depend on the machine and its load.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import threading
import time

import numpy as np
from _servers import start_all, stop

from drivers.camera.publisher import FrameStreamServer
from drivers.camera.source import FrameStreamSource
from drivers.camera.stream import ENCODINGS, encode_frame
from hil_bench.plant import Plant
from hil_bench.scenarios import load_scenario
from hil_bench.scenarios.plant import plant_config_from_scenario
from hil_bench.vision.render import Renderer

#: how far apart two period-error p99s must be to differ, us (a spin to the deadline
#: reads 0.1-1.7 us late at p99 under FIFO: bench_loop_jitter.py)
PERIOD_RESOLUTION_US = 2.0


def _ms(values: list[float]) -> str:
    a = np.asarray(values) * 1e3
    return f"{np.percentile(a, 50):7.2f} {np.percentile(a, 99):7.2f} {a.max():7.2f}"


def bench(encoding: str, n: int, plant: Plant) -> tuple[dict[str, list[float]], int]:
    """Per-stage times, s, for ``n`` frames of ``plant`` in ``encoding``; payload bytes."""
    admitted = threading.Event()
    server = FrameStreamServer(encoding=ENCODINGS[encoding], on_connect=admitted.set)
    server.start()
    source = FrameStreamSource(*server.address)
    if not admitted.wait(5.0):
        raise SystemExit("the camera client was not admitted")
    times: dict[str, list[float]] = {
        "whole": [], "render": [], "encode": [], "deliver": [], "total": []
    }  # fmt: skip
    whole = Renderer(plant.camera, plant._world.client_id, windowed=False)  # the peer
    size = 0
    try:
        for k in range(n):
            plant.apply_velocity(np.array([20.0, -10.0, 0.0]), 0.02)
            tw = time.perf_counter()
            whole.render()
            t0 = time.perf_counter()
            frame = plant.render_frame()
            t1 = time.perf_counter()
            size = len(encode_frame(k, plant.time_s, frame, ENCODINGS[encoding]))
            t2 = time.perf_counter()
            server.publish(plant.time_s, frame)
            got = source.read_at(plant.time_s, 5.0)
            t3 = time.perf_counter()
            if got is None:
                raise SystemExit(f"frame {k} did not arrive: {source.last_error}")
            times["whole"].append(t0 - tw)
            times["render"].append(t1 - t0)
            times["encode"].append(t2 - t1)
            times["deliver"].append(t3 - t2)
            times["total"].append((t1 - t0) + (t3 - t2))
    finally:
        source.close()
        server.close()
    return times, size


def _plant_server(*extra: str) -> tuple[subprocess.Popen[str], int, int | None]:
    """``hil-bench plant`` on free ports: the process, its port and its camera port."""
    args = [sys.executable, "-m", "hil_bench.cli", "plant", "--port", "0", "--watchdog-ms", "100"]
    patterns = [r"socket hilbench/1 listening on \S+:(\d+)"]
    if "--camera-port" in extra:
        patterns.append(r"camera stream HBCF/1 listening on \S+:(\d+)")
    proc, matches = start_all([*args, *extra], patterns)
    camera = int(matches[1].group(1)) if len(matches) > 1 else None
    return proc, int(matches[0].group(1)), camera


def _realtime_arm(
    duration_s: float, rate_hz: float | None, encoding: str, fifo: int | None = None
) -> dict[str, float]:
    """One real-time run (``fifo``: the plant's command path and the controller's loop
    SCHED_FIFO at that priority); what it measured."""
    import tempfile
    from pathlib import Path

    from hil_bench.runner import run_scenario
    from hil_bench.telemetry import read_run_log

    extra = () if rate_hz is None else (
        "--camera-port", "0", "--camera-rate-hz", str(rate_hz), "--camera-encoding", encoding
    )  # fmt: skip
    if fifo is not None:
        extra = (*extra, "--fifo-priority", str(fifo))
    proc, port, camera = _plant_server("--scenario", "paper-static", *extra)
    try:
        uri = f"socket://127.0.0.1:{port}" + ("" if camera is None else f"?camera=stream:{camera}")
        mode = "rendered" if camera is not None else "analytic"
        overrides = [
            'run.time_mode="realtime"',
            f'run.mode="{mode}"',
            f"run.duration_s={duration_s}",
            f'run.driver="{uri}"',
        ] + ([] if fifo is None else [f"run.realtime.fifo_priority={fifo}"])
        scenario, path = load_scenario("paper-static", overrides)
        with tempfile.TemporaryDirectory() as tmp:
            result = run_scenario(scenario, Path(tmp) / "run", base_dir=path.parent, figures=False)
            log = read_run_log(result.log_path)
    finally:
        stop(proc)
    capture = np.asarray(log["capture_s"], dtype=float)
    frames = np.unique(capture[np.isfinite(capture)])
    age = np.asarray(log["frame_age_s"], dtype=float)
    age = age[np.isfinite(age)]
    return {
        "overruns": float(np.nansum(np.asarray(log["overrun"], dtype=float))),
        "period_p99_us": float(np.nanpercentile(np.abs(log["period_error_s"]), 99)) * 1e6,
        "ack_p99_us": float(np.nanpercentile(log["t_send_s"], 99)) * 1e6,
        "frame_hz": (frames.size - 1) / float(frames[-1] - frames[0]) if frames.size > 1 else 0.0,
        "age_p50_ms": float(np.percentile(age, 50)) * 1e3 if age.size else float("nan"),
        "age_p99_ms": float(np.percentile(age, 99)) * 1e3 if age.size else float("nan"),
        "reason": 0.0 if result.reason in ("duration", "stop_condition") else 1.0,
    }


def realtime(
    duration_s: float, rates_hz: list[float], encodings: list[str], fifo: int | None = None
) -> None:
    """The real-time comparison (see the module docstring)."""
    load_before = os.getloadavg()
    scheduling = "normal scheduling" if fifo is None else f"SCHED_FIFO {fifo} (plant and loop)"
    print(
        f"real time, paper-static at 50 Hz, {duration_s:g} s a run; plant subprocess; {scheduling}"
    )
    base = _realtime_arm(duration_s, None, "raw", fifo)
    header = (
        "arm                      overruns  period p99 us  ack p99 us  frames Hz  age p50/p99 ms"
    )
    print(header)

    def row(name: str, m: dict[str, float]) -> None:
        print(
            f"{name:24s} {m['overruns']:8.0f}  {m['period_p99_us']:13.0f}  {m['ack_p99_us']:10.0f}"
            f"  {m['frame_hz']:9.1f}  {m['age_p50_ms']:6.1f} / {m['age_p99_ms']:.1f}"
        )

    row("no stream (baseline)", base)
    for encoding in encodings:
        for rate_hz in rates_hz:
            m = _realtime_arm(duration_s, rate_hz, encoding, fifo)
            row(f"stream {rate_hz:g} Hz {encoding}", m)
            checks = {
                "zero overruns": m["overruns"] == 0,
                f"period p99 <= baseline + {PERIOD_RESOLUTION_US:g} us": m["period_p99_us"]
                <= base["period_p99_us"] + PERIOD_RESOLUTION_US,
                "ack p99 <= 1.2 x baseline": m["ack_p99_us"] <= 1.2 * base["ack_p99_us"],
                "age p99 <= frame period + 5 ms": m["age_p99_ms"] <= 1e3 / rate_hz + 5.0,
            }
            print("    " + "; ".join(f"{k}: {'yes' if v else 'NO'}" for k, v in checks.items()))
    load_after = os.getloadavg()
    print(
        f"load average before / after: {' '.join(f'{v:.2f}' for v in load_before)} / "
        f"{' '.join(f'{v:.2f}' for v in load_after)}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=200, help="frames per encoding")
    parser.add_argument("--encodings", nargs="+", default=["raw", "png"], choices=ENCODINGS)
    parser.add_argument("--realtime", action="store_true", help="the real-time comparison")
    parser.add_argument("--duration-s", type=float, default=60.0, help="--realtime: per run")
    parser.add_argument("--rates", default="25,60", help="--realtime: stream rates, Hz")
    parser.add_argument(
        "--fifo",
        type=int,
        metavar="PRIORITY",
        help="--realtime: run the plant's command path (--fifo-priority) and the controller's "
        "loop (run.realtime.fifo_priority) SCHED_FIFO at this priority, in every arm",
    )
    args = parser.parse_args()
    if args.realtime:
        rates = [float(r) for r in args.rates.split(",")]
        realtime(args.duration_s, rates, args.encodings, args.fifo)
        return
    scenario, path = load_scenario("paper-static", ["run.mode=rendered"])
    plant = Plant(plant_config_from_scenario(scenario, path.parent))
    plant.reset_hand_px(scenario.plant.hand_start_px)
    print(
        f"python {platform.python_version()}, {platform.machine()}, "
        f"camera {plant.camera.width_px}x{plant.camera.height_px} px, {args.n} frames"
    )
    print(
        f"{'encoding':8s} {'bytes':>8s}  {'stage':8s} {'p50 ms':>7s} {'p99 ms':>7s} {'max ms':>7s}"
    )
    for encoding in args.encodings:
        times, size = bench(encoding, args.n, plant)
        for stage, values in times.items():
            print(f"{encoding:8s} {size:8d}  {stage:8s} {_ms(values)}")
    plant.close()


if __name__ == "__main__":
    main()
