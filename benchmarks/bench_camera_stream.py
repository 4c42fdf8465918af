"""Cost per frame over the camera stream: render + encode + send + receive + decode.

Builds ``paper-static``'s plant (the ``workcell`` camera, 582 x 512 px), a
:class:`FrameStreamServer` and a :class:`FrameStreamSource` on loopback in this
process (the source's reader thread receives and decodes), and for ``--n``
frames per encoding measures on the monotonic clock:

* ``render`` -- ``plant.render_frame()`` (PyBullet TinyRenderer);
* ``encode`` -- ``encode_frame`` (header + raw bytes, or cv2.imencode PNG);
* ``deliver`` -- ``publish`` called (encode + send) -> the frame handed out by
  ``read_at`` (send + receive + decode, the reader thread's wake-up);
* ``total`` -- render start -> frame handed out (what one lockstep step pays).

    .venv/bin/python benchmarks/bench_camera_stream.py             # raw and png, 200 frames
    .venv/bin/python benchmarks/bench_camera_stream.py --n 50 --encodings png

Not a test: the figures depend on the machine and its load.
"""

from __future__ import annotations

import argparse
import platform
import threading
import time

import numpy as np

from drivers.camera.publisher import FrameStreamServer
from drivers.camera.source import FrameStreamSource
from drivers.camera.stream import ENCODINGS, encode_frame
from hil_bench.plant import Plant
from hil_bench.scenarios import load_scenario
from hil_bench.scenarios.plant import plant_config_from_scenario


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
    times: dict[str, list[float]] = {"render": [], "encode": [], "deliver": [], "total": []}
    size = 0
    try:
        for k in range(n):
            plant.apply_velocity(np.array([20.0, -10.0, 0.0]), 0.02)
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
            times["render"].append(t1 - t0)
            times["encode"].append(t2 - t1)
            times["deliver"].append(t3 - t2)
            times["total"].append((t1 - t0) + (t3 - t2))
    finally:
        source.close()
        server.close()
    return times, size


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=200, help="frames per encoding")
    parser.add_argument("--encodings", nargs="+", default=["raw", "png"], choices=ENCODINGS)
    args = parser.parse_args()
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
