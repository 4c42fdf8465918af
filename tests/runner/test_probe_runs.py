"""Calibration-free runs: the controller probes for its control directions, then converges.

``paper-static`` with Table I and no pairing given (the probe is the default; or
``decouple = "probe"``),
the camera turned, tilted or mirrored. Where the camera is turned by 90 or 270 deg,
the scenario's target (200, -100) px lies outside the SCARA's reach or inside its
core, so there the target is put at the image point of the same work-plane point
(docs/calibration-free.md): the probe and the control are what is tested, not reach.
The camera model sets the scenarios up; the controller never sees it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hil_bench.controllers.pairing import pairing_from_jacobian
from hil_bench.runner import RunResult, run_scenario
from hil_bench.scenarios import load_scenario
from hil_bench.vision.camera import CameraModel

WORKCELL = CameraModel.from_preset("workcell")
TARGET_MM = WORKCELL.backproject_px((200.0, -100.0), 0.0)  # paper-static's target point


def _probe_run(tmp_path: Path, overrides: list[str]) -> tuple[RunResult, dict[str, Any], Any]:
    scenario, path = load_scenario("paper-static", overrides)
    result = run_scenario(scenario, tmp_path / "r", base_dir=path.parent, figures=False)
    meta = json.loads((tmp_path / "r" / "meta.json").read_text(encoding="utf-8"))
    return result, meta, scenario


def _same_target_point(camera: str) -> list[str]:
    scenario, _ = load_scenario("paper-static", [camera])
    px = scenario.plant.camera_model().project_point_mm(TARGET_MM)
    return [camera, f"plant.target.position_px=[{px[0]:.3f}, {px[1]:.3f}]"]


CASES = {
    "roll-0": [],
    "roll-90": [*_same_target_point("plant.camera.roll_deg=90")],
    "roll-180": ["plant.camera.roll_deg=180"],
    "roll-270": [*_same_target_point("plant.camera.roll_deg=270")],
    "tilt-30": ["plant.camera.tilt_x_deg=30"],
    "mirrored-decoupled": ["plant.camera.mirrored=true", 'controller.decouple="probe"'],
    "kuka": ["plant.robot=kuka_iiwa"],
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_paper_static_converges_with_the_probed_directions(tmp_path: Path, case: str) -> None:
    result, meta, scenario = _probe_run(tmp_path, CASES[case])
    assert result.stop is None, result.stop
    assert result.summary.final_error_px < 2.0
    assert result.summary.samples_to_settle is not None  # settled inside 10 px and stayed
    assert result.summary.rms_error_tail_px < 1.5
    probe = meta["probe"]
    assert probe["finished"]
    assert probe["ticks"] == 65  # 1.3 s at 20 ms, counted in the run's time
    if case.endswith("decoupled"):
        return
    # the probe's pairing is the one the true Jacobian at the start would give
    camera = scenario.plant.camera_model()
    start_mm = camera.backproject_px(scenario.plant.hand_start_px, 0.0)
    truth = pairing_from_jacobian(camera.jacobian_px_per_mm(start_mm))
    assert tuple(probe["map"]) == truth.names()


def test_the_probe_refuses_when_the_hand_starts_outside_the_image(tmp_path: Path) -> None:
    result, meta, _ = _probe_run(tmp_path, ["plant.hand_start_px=[320, 0]"])
    assert result.stop is not None
    assert result.stop.reason == "probe_failed"
    assert "the hand is not seen" in result.stop.message
    assert result.exit_code != 0
    assert meta["probe"] == {"finished": False}


def test_the_probe_refuses_a_step_that_the_image_noise_swamps(tmp_path: Path) -> None:
    result, _, _ = _probe_run(tmp_path, ["controller.probe.step_mm=0.5"])
    assert result.stop is not None
    assert result.stop.reason == "probe_failed"
    assert "below 6 x the noise" in result.stop.message


def test_a_rendered_probe_agrees_with_the_analytic_one(tmp_path: Path) -> None:
    common = ["plant.camera.roll_deg=180", "run.duration_s=1.2"]
    _, analytic, _ = _probe_run(tmp_path / "a", common)
    _, rendered, _ = _probe_run(tmp_path / "b", [*common, 'run.mode="rendered"'])
    assert rendered["probe"]["map"] == analytic["probe"]["map"] == ["-x", "-y"]
    np.testing.assert_allclose(
        rendered["probe"]["response_px_per_mm"], analytic["probe"]["response_px_per_mm"], atol=0.15
    )


def test_the_probes_gains_can_replace_j_hat(tmp_path: Path) -> None:
    result, meta, scenario = _probe_run(tmp_path, ['controller.j_hat="probe"'])
    assert result.stop is None
    assert result.summary.final_error_px < 2.0
    camera = scenario.plant.camera_model()
    start_mm = camera.backproject_px(scenario.plant.hand_start_px, 0.0)
    true_gains = np.diag(camera.jacobian_px_per_mm(start_mm)[:, :2])  # workcell: diagonal
    np.testing.assert_allclose(meta["probe"]["j_hat"], true_gains, atol=0.15)
    table_1 = meta["controller_params"]["x"]["j_hat_px_per_mm"]  # the preset's, unchanged
    assert table_1 != meta["probe"]["j_hat"][0]


def test_the_probe_runs_over_can_too(tmp_path: Path) -> None:
    from tests.drivers.can.conftest import virtual_node

    camera = ["plant.camera.roll_deg=180"]
    with virtual_node(tuple(camera[:1])) as node:
        result, meta, _ = _probe_run(
            tmp_path, [*camera, f'run.driver="can://virtual/{node.channel}?client_id=9"']
        )
    assert result.stop is None
    assert meta["probe"]["map"] == ["-x", "-y"]
    assert result.summary.final_error_px < 2.0


def test_a_probe_run_draws_what_the_probe_saw_and_chose(tmp_path: Path) -> None:
    scenario, path = load_scenario("paper-static", ["run.duration_s=1.2"])
    result = run_scenario(scenario, tmp_path / "r", base_dir=path.parent, figures=True)
    assert tmp_path / "r" / "probe.png" in result.figures
    assert (tmp_path / "r" / "probe.png").stat().st_size > 10_000


def test_the_probe_finds_the_directions_in_real_time_too(tmp_path: Path) -> None:
    # the in-process plant on the wall clock (its 16 ms servo cycle beside the 20 ms
    # loop): the probe's rests skip repeated observations; only its choice is checked
    result, meta, _ = _probe_run(
        tmp_path,
        [
            "plant.camera.roll_deg=90",
            'run.time_mode="realtime"',
            "run.duration_s=1.3",
        ],
    )
    assert meta["probe"]["finished"]
    assert meta["probe"]["map"] == ["-y", "+x"]
    # (a real-time run keeps no columns in its loop: its end reads the log back)
    assert result.columns["sample"].dtype == np.int64


def test_the_papers_own_camera_pose_converges_when_the_probe_may_drive_the_quill(
    tmp_path: Path,
) -> None:
    # the paper pose sees robot x weakly (0.1-0.2 px/mm): probing x, y and z, the probe
    # pairs image x with +y and image y with -z, as docs/camera.md finds from the model
    camera = CameraModel.from_preset("paper")
    start = camera.project_point_mm(WORKCELL.backproject_px((0.0, 0.0), 0.0))
    target = camera.project_point_mm(TARGET_MM)
    result, meta, _ = _probe_run(
        tmp_path,
        [
            'plant.camera="paper"',
            'controller.probe.axes=["x", "y", "z"]',
            "controller.probe.step_mm=40",
            f"plant.hand_start_px=[{start[0]:.3f}, {start[1]:.3f}]",
            f"plant.target.position_px=[{target[0]:.3f}, {target[1]:.3f}]",
        ],
    )
    assert result.stop is None, result.stop
    assert meta["probe"]["map"] == ["+y", "-z"]
    assert result.summary.final_error_px < 2.0
