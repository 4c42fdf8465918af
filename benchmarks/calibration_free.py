"""The paper's calibration-free claim, measured: paper-static over camera poses.

Runs ``paper-static`` (Table I unchanged, lockstep, analytic, seed 1) with the
controller finding its directions by probing (``controller.pairing = "probe"``, the
default, and again with ``controller.decouple = "probe"``) for each camera pose:

* the ``workcell`` camera turned about its optical axis, 0 to 345 deg in 15 deg steps;
* tilted by 15, 30 and 45 deg about its image x axis, and about its image y axis
  (around the work-plane point it looks at);
* mirrored;
* the paper's literal pose (the ``paper`` preset), also probing the quill (z) too;
* the KUKA iiwa instead of the SCARA.

The task is the same in every pose: the hand starts at the work-plane point the
``workcell`` camera sees at (0, 0) px and goes to the one it sees at (200, -100) px;
each pose's scenario gives their image positions in that camera (the camera model
sets the scenario up; the controller never sees it). Prints a markdown table (settle
sample, counted from the approach's start after the probe; final error; the outcome:
``converged`` = settled inside 10 px with a final error under 2 px and a last-2-s RMS
under 1.5 px, or the supervisor's stop; what the probe chose) and writes a plot of
the settle time against the rotation.

    .venv/bin/python benchmarks/calibration_free.py [--out docs/figures]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hil_bench.compare import same_task_px  # noqa: E402
from hil_bench.runner import run_scenario  # noqa: E402
from hil_bench.scenarios import load_scenario  # noqa: E402


def poses() -> list[tuple[str, list[str]]]:
    """(label, overrides) for each pose."""
    out = [(f"roll {deg}", [f"plant.camera.roll_deg={deg}"]) for deg in range(0, 360, 15)]
    for axis in ("x", "y"):
        for deg in (15, 30, 45):
            out.append((f"tilt {axis} {deg}", [f"plant.camera.tilt_{axis}_deg={deg}"]))
    out.append(("mirrored", ["plant.camera.mirrored=true"]))
    out.append(("paper pose", ['plant.camera="paper"']))
    out.append(
        (
            "paper pose, probe x y z, 40 mm",
            ['plant.camera="paper"', 'controller.probe.axes=["x", "y", "z"]',
             "controller.probe.step_mm=40"],
        )
    )  # fmt: skip
    out.append(("kuka iiwa", ["plant.robot=kuka_iiwa"]))
    return out


def run(label: str, camera: list[str], mode: str) -> dict[str, Any]:
    """One run; its row of the table."""
    scenario, _ = load_scenario("paper-static", camera)
    model = scenario.plant.camera_model()
    start, target = same_task_px(camera)
    row: dict[str, Any] = {"pose": label, "mode": mode}
    if not (model.in_image(start, 20.0) and model.in_image(target, 20.0)):
        row.update(verdict="not in view", settle=None, final=None, chose="")
        return row
    probe = 'controller.decouple="probe"' if mode == "decouple" else 'controller.pairing="probe"'
    overrides = [
        *camera,
        probe,
        f"plant.hand_start_px=[{start[0]:.3f}, {start[1]:.3f}]",
        f"plant.target.position_px=[{target[0]:.3f}, {target[1]:.3f}]",
    ]
    scenario, path = load_scenario("paper-static", overrides)
    with tempfile.TemporaryDirectory() as tmp:
        result = run_scenario(scenario, Path(tmp) / "r", base_dir=path.parent, figures=False)
        meta = json.loads((Path(tmp) / "r" / "meta.json").read_text(encoding="utf-8"))
    summary = result.summary
    probe_meta = meta.get("probe", {})
    if result.stop is not None:
        verdict = f"stopped: {result.stop.reason}"
    elif (
        summary.samples_to_settle is not None
        and (summary.final_error_px or math.inf) < 2.0
        and (summary.rms_error_tail_px or math.inf) < 1.5
    ):
        verdict = "converged"
    else:
        verdict = "ran, did not settle"
    row.update(
        verdict=verdict,
        settle=summary.samples_to_settle,
        final=summary.final_error_px,
        chose=" / ".join(probe_meta.get("map", [])),
        message=result.stop.message if result.stop is not None else "",
    )
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "figures")
    args = parser.parse_args()
    rows = [
        run(label, camera, mode) for label, camera in poses() for mode in ("pairing", "decouple")
    ]
    print("| pose | probe | settle sample | final error px | verdict | the probe chose |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        settle = "\u2013" if r["settle"] is None else str(r["settle"])
        final = "\u2013" if r["final"] is None else f"{r['final']:.2f}"
        print(f"| {r['pose']} | {r['mode']} | {settle} | {final} | {r['verdict']} | {r['chose']} |")
    for r in rows:
        if r.get("message"):
            print(f"- {r['pose']}, {r['mode']}: {r['message']}")
    from hil_bench.telemetry.chart import Chart

    chart = Chart(6, 4.5, dpi=110)
    panel = chart.panel(0.12, 0.12, 0.97, 0.9)
    for k, (mode, marker) in enumerate((("pairing", "o"), ("decouple", "x"))):
        points = [
            (float(r["pose"].split()[1]), r["settle"] * 0.02)
            for r in rows
            if r["pose"].startswith("roll") and r["mode"] == mode and r["settle"] is not None
        ]
        if points:
            angles, settle_s = zip(*points, strict=True)
            panel.plot(angles, settle_s, linestyle="", marker=marker, color=f"C{k}",
                       label=f"probe {mode}")  # fmt: skip
    panel.title("paper-static: settle time after the probe against the camera's roll")
    panel.xlabel("camera roll (deg)")
    panel.ylabel("settle time (s, after the probe)")
    panel.grid()
    panel.legend(loc="best", fontsize=8)
    args.out.mkdir(parents=True, exist_ok=True)
    target = args.out / "calibration_free_roll.png"
    chart.save(target)
    print(f"figure: {target}")


if __name__ == "__main__":
    main()
