"""Speed and acceleration of the hand at the plant's limits, measured from its true positions.

Not a timing benchmark: a measurement of the plant service's limits
(docs/plant.md, "Limits at the edges"), deterministic (lockstep, seeded). Two parts:

* **pushes**: from the start pose of ``paper-static``, a set-point held for 150 servo
  cycles of 16 ms into each of 12 directions (every face of the workspace box, the
  outer and inner reach, the shoulder's end stops), at 400 mm/s and at 1e5 mm/s;
* **sequences**: ``--sequences N`` random set-point sequences (1..8 segments, each a
  direction into an edge or anywhere, a speed of 0, 50, 400, 1000, 3000 or 1e5 mm/s,
  held 1..40 cycles), seeded by ``--seed``.

Speed = displacement over one servo cycle / the cycle; acceleration = change of that
velocity between consecutive cycles / the cycle. Prints the peaks per push and the
distribution of each sequence's peak acceleration, in units of the limits. Run it on
another tree (an older commit) with ``PYTHONPATH=DIR python DIR/benchmarks/...`` or
by pointing ``--tree`` at it.

    .venv/bin/python benchmarks/probe_plant_limits.py [--sequences 1000] [--seed 1]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sequences", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--tree", type=Path, default=Path(__file__).resolve().parents[1])
    args = parser.parse_args()
    sys.path.insert(0, str(args.tree))
    from hil_bench.scenarios import load_scenario
    from hil_bench.server import SessionOptions
    from tests.helpers import core_for, hand_velocities_mm_s

    scenario, _ = load_scenario("paper-static", ["plant.noise.clip_px=0", "plant.noise.sigma_px=0"])
    servo_s = 0.016
    core = core_for(scenario, servo_period_s=servo_s)

    def run(segments: list[tuple[np.ndarray, int]]) -> tuple[float, float, float, float]:
        if core.holder is not None:
            core.close_session(core.holder)
        session = core.open_session("probe", SessionOptions(lockstep=True, period_s=servo_s))
        session.enable()
        v = hand_velocities_mm_s(session, segments, servo_s)
        speed = float(np.linalg.norm(v, axis=1).max())
        accel = 0.0
        if len(v) > 1:
            accel = float((np.linalg.norm(np.diff(v, axis=0), axis=1) / servo_s).max())
        return speed, accel, session.max_speed_mm_s, session.max_accel_mm_s2

    edges = [
        (1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1),
        (1, 1, 0), (-1, 1, 0), (1, -1, 0), (-1, -1, 0), (1, 0, 1), (0, -1, -1),
    ]  # fmt: skip
    print(f"tree {args.tree}")
    print("pushes (150 cycles of 16 ms from the start pose): peak speed mm/s, peak accel mm/s2")
    accels, speeds = [], []
    for direction in edges:
        unit = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
        for speed_cmd in (400.0, 1e5):
            speed, accel, _, _ = run([(unit * speed_cmd, 150)])
            end = np.round(core.session("probe").plant.hand_position_mm(), 1)
            line = f"{direction!s:12s} {speed_cmd:>8.0f}  {speed:8.1f}  {accel:9.0f}"
            print(f"  {line}  ends at {end}")
            accels.append(accel)
            speeds.append(speed)
    print(f"  peak speed {max(speeds):.1f} mm/s, peak accel {max(accels):.0f} mm/s2")

    rng = np.random.default_rng(args.seed)
    peaks, top_speed = [], 0.0
    for _ in range(args.sequences):
        segments = []
        for _ in range(int(rng.integers(1, 9))):
            if rng.random() < 0.5:
                direction = np.asarray(edges[int(rng.integers(len(edges)))], dtype=float)
            else:
                direction = rng.uniform(-1.0, 1.0, 3)
            norm = float(np.linalg.norm(direction))
            speed_cmd = float(rng.choice([0.0, 50.0, 400.0, 1000.0, 3000.0, 1e5]))
            velocity = direction / norm * speed_cmd if norm > 1e-6 else np.zeros(3)
            segments.append((velocity, int(rng.integers(1, 41))))
        speed, accel, v_max, a_max = run(segments)
        peaks.append(accel / a_max)
        top_speed = max(top_speed, speed / v_max)
    if peaks:
        p = np.asarray(peaks)
        print(f"sequences: {len(p)} (seed {args.seed}); peak speed {top_speed:.5f} x the limit")
        median, p99 = np.median(p), np.quantile(p, 0.99)
        print(f"  peak accel / limit: median {median:.3f}, p99 {p99:.3f}, max {p.max():.3f}")
        print(f"  sequences above 1.1 x: {int((p > 1.1).sum())}, above 2 x: {int((p > 2.0).sum())}")
    core.close()


if __name__ == "__main__":
    main()
