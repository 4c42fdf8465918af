"""Where a windowed frame differs from the whole one: paper-static's rendered run, frame by frame.

Runs ``paper-static`` in lockstep, rendered (``hil-bench run --render``, into a
temporary folder), then puts a render-only plant at each sample's joints from the
run log and renders that state twice: in the windows that hold shapes (as every run
does) and whole (``Renderer(windowed=False)``). It prints how many frames differ,
in how many pixels at most, how many of those lie on an edge of the whole frame and
how many inside a surface (an equal-depth tie: the quill's foot lies on the target
tile), and how far the detected hand and target move between the two. Exit status 0
when they move by at most 0.05 px.

    .venv/bin/python benchmarks/windowed_render_ties.py

Not a timing benchmark: its figures are deterministic (docs/camera.md, "How a frame
is rendered").
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from hil_bench.errors import FeatureNotFoundError
from hil_bench.plant import Plant
from hil_bench.scenarios import load_scenario
from hil_bench.scenarios.plant import plant_config_from_scenario
from hil_bench.telemetry import read_run_log
from hil_bench.vision.detect import HAND_MARKER, TARGET, detect_feature_px
from hil_bench.vision.render import Renderer


def _inside(differ: np.ndarray, whole: np.ndarray) -> int:
    """Differing pixels whose 3 x 3 neighbourhood in the whole frame is one colour."""
    inside = 0
    for row, col in np.argwhere(differ):
        around = whole[max(row - 1, 0) : row + 2, max(col - 1, 0) : col + 2].reshape(-1, 3)
        inside += len(np.unique(around, axis=0)) < 2
    return inside


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        subprocess.run(
            [sys.executable, "-m", "hil_bench.cli", "run", "--render", "--no-progress",
             "--no-figures", "--out", str(out)],
            check=True, stdout=subprocess.DEVNULL,
        )  # fmt: skip
        log = read_run_log(out / "run.csv")
    joint_columns = [c for c in log if c.startswith("q_")]
    scenario, path = load_scenario("paper-static", ["run.mode=rendered"])
    differing: list[int] = []
    inside = 0
    moved_px = 0.0
    with Plant(plant_config_from_scenario(scenario, path.parent)) as plant:
        world = plant._world
        whole = Renderer(plant.camera, world.client_id, windowed=False)
        windowed = Renderer(plant.camera, world.client_id)
        joints = np.column_stack([np.asarray(log[c], dtype=float) for c in joint_columns])
        for q in joints:
            if not np.isfinite(q).all():
                continue
            world.set_joint_positions(q)
            world.sync_marker()
            a, b = windowed.render(), whole.render()
            differ = (a != b).any(axis=2)
            if not differ.any():
                continue
            differing.append(int(differ.sum()))
            inside += _inside(differ, b)
            for feature, occluder in ((HAND_MARKER, None), (TARGET, HAND_MARKER)):
                try:
                    shift = detect_feature_px(a, feature, occluder) - detect_feature_px(
                        b, feature, occluder
                    )
                except FeatureNotFoundError:
                    continue
                moved_px = max(moved_px, float(np.abs(shift).max()))
    frames, total = len(joints), sum(differing)
    print(f"paper-static, rendered, {frames} frames: {len(differing)} differ, windowed and whole")
    if differing:
        most, median = max(differing), int(np.median(differing))
        print(f"  pixels differing in a frame: at most {most}, median {median}")
        print(f"  of the {total} in all, {total - inside} on an edge, {inside} inside a surface")
    print(f"  detected hand and target moved by at most {moved_px:.3f} px")
    return 0 if moved_px <= 0.05 else 1


if __name__ == "__main__":
    raise SystemExit(main())
