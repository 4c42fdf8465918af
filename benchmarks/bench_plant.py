"""Milliseconds per control period of the plant's stages (not a test).

Run: ``.venv/bin/python benchmarks/bench_plant.py [--repeats N] [--period-s S]``

Each stage is timed with ``time.perf_counter`` around one call, repeated N times
after a warm-up; medians (and 90th percentiles) are printed in ms. Stages:
motion (one ``apply_velocity`` with the resolved-rate solve: kinematic, the
default, integrates the joint rates; physics steps PyBullet's motors over whole
sub-steps), render (one 582 x 512 TinyRenderer frame), detect (OpenCV detection of hand
and target on that frame), rendered sample (``observe("rendered")`` = render +
detect + noise) and analytic sample (``observe("analytic")``).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np

from hil_bench.plant import Plant, PlantConfig
from hil_bench.plant.targets import StaticTarget
from hil_bench.vision.detect import detect_hand_and_target


def _time_ms(fn: Callable[[], object], repeats: int) -> tuple[float, float]:
    for _ in range(3):
        fn()
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        samples.append((time.perf_counter() - start) * 1000.0)
    return float(np.median(samples)), float(np.percentile(samples, 90))


def _motion_ms(robot: str, dynamics: str, repeats: int, period_s: float) -> tuple[float, float]:
    config = PlantConfig(
        robot=robot,
        dynamics=dynamics,  # type: ignore[arg-type]
        target=StaticTarget((60, -40)),
    )
    with Plant(config) as plant:
        plant.reset_hand_mm([100.0, -250.0, 0.0])
        direction = [1.0]

        def motion() -> None:
            direction[0] = -direction[0]
            plant.apply_velocity([50.0 * direction[0], 30.0, 0.0], period_s)

        return _time_ms(motion, repeats)


def bench(robot: str, render_robot: bool, repeats: int, period_s: float) -> None:
    config = PlantConfig(robot=robot, render_robot=render_robot, target=StaticTarget((60, -40)))
    with Plant(config) as plant:
        plant.reset_hand_mm([100.0, -250.0, 0.0])
        frame = plant.render_frame()
        steps = plant.substeps_for(period_s)
        rows = {
            "motion, kinematic": _motion_ms(robot, "kinematic", repeats, period_s),
            f"motion, physics ({steps} steps)": _motion_ms(robot, "physics", repeats, period_s),
            "render 582x512": _time_ms(plant.render_frame, repeats),
            "detect": _time_ms(lambda: detect_hand_and_target(frame), repeats),
            "rendered sample": _time_ms(lambda: plant.observe("rendered"), repeats),
            "analytic sample": _time_ms(lambda: plant.observe("analytic"), repeats),
        }
    label = f"{robot}, robot {'drawn' if render_robot else 'hidden'}"
    print(f"\n{label}: ms per control period of {period_s * 1000:.2f} ms, {repeats} runs")
    for name, (median, p90) in rows.items():
        print(f"  {name:<28} median {median:7.3f}   p90 {p90:7.3f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=200)
    parser.add_argument("--period-s", type=float, default=4.0 / 240.0)
    args = parser.parse_args()
    for robot, render_robot in (("scara_604s", True), ("scara_604s", False), ("kuka_iiwa", False)):
        bench(robot, render_robot, args.repeats, args.period_s)


if __name__ == "__main__":
    main()
