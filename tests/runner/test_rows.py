"""Run-log rows: where the logged truth and the robot's state come from."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from drivers.types import Observation, RobotState, Truth
from hil_bench.adrc.presets import controller_preset
from hil_bench.cli import main
from hil_bench.controllers import AxisPairing
from hil_bench.controllers.adrc_law import AdrcLaw
from hil_bench.plant.world import RobotWorld
from hil_bench.runner.controller import EyeHandController
from hil_bench.runner.rows import RowBuilder, joint_columns, run_log_columns
from hil_bench.runtime.loop import Tick, TickOutcome
from hil_bench.runtime.timing import TickTiming
from hil_bench.scenarios import load_scenario
from hil_bench.telemetry import read_run_log
from hil_bench.types import RobotStatus
from robots import robot_description

_TIMING = TickTiming(0.0, math.nan, math.nan, math.nan, 1e-5, 0.0, 1e-6, 1e-6, 1e-5, 0)
_TICK = Tick(0, 0, 0.0, 0.02, 0.02)


def _row(truth: Truth) -> dict[str, object]:
    controller = EyeHandController(AdrcLaw(controller_preset("table1"), 0.02), 0.02, AxisPairing())
    obs = Observation(seq=0, stamp_s=0.0, hand_px=(10.0, 0.0), target_px=(100.4, -0.3), truth=truth)
    return RowBuilder(controller).row(TickOutcome(_TICK, obs, None, _TIMING, final=True))


def test_the_true_target_is_logged_from_the_truth_not_from_the_detection() -> None:
    truth = Truth(
        (10.0, 0.0),
        ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
        (0.0, 0.0, 0.0),
        target_px_true=(100.0, 0.0),
    )
    row = _row(truth)
    assert (row["ref_x_px"], row["ref_y_px"]) == (100.4, -0.3)  # what the camera measured
    assert (row["true_ref_x_px"], row["true_ref_y_px"]) == (100.0, 0.0)
    assert row["true_error_px"] == pytest.approx(90.0)


def test_without_a_true_target_the_measured_one_stands_in() -> None:
    truth = Truth((10.0, 0.0), ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)), (0.0, 0.0, 0.0))
    row = _row(truth)
    assert (row["true_ref_x_px"], row["true_ref_y_px"]) == (100.4, -0.3)
    assert row["true_error_px"] == pytest.approx(math.dist((10.0, 0.0), (100.4, -0.3)))


def _state_row(joints: tuple[float, ...]) -> dict[str, object]:
    controller = EyeHandController(AdrcLaw(controller_preset("table1"), 0.02), 0.02, AxisPairing())
    state = RobotState((12.5, -380.0, 0.25), joints, RobotStatus.ENABLED, -1, math.nan)
    obs = Observation(
        seq=0, stamp_s=0.0, hand_px=(10.0, 0.0), target_px=(1.0, 0.0), robot_state=state
    )
    builder = RowBuilder(controller, joint_columns=joint_columns(robot_description("scara_604s")))
    return builder.row(TickOutcome(_TICK, obs, None, _TIMING, final=True))


def test_the_robot_s_hand_and_joints_are_logged_in_their_units() -> None:
    assert run_log_columns(joint_columns(robot_description("scara_604s")))[-4:] == (
        "q_joint1_shoulder_rad",
        "q_joint2_elbow_rad",
        "q_joint3_quill_m",  # prismatic: m, as the URDF and PyBullet give it
        "q_joint4_roll_rad",
    )
    row = _state_row((-0.75, -1.65, 0.105, 0.0))
    assert (row["hand_x_mm"], row["hand_y_mm"], row["hand_z_mm"]) == (12.5, -380.0, 0.25)
    assert row["q_joint3_quill_m"] == 0.105
    assert row["q_joint1_shoulder_rad"] == -0.75


@pytest.mark.parametrize("joints", [(), (0.1, 0.2)])
def test_a_report_without_the_robot_s_joints_leaves_their_columns_blank(
    joints: tuple[float, ...],
) -> None:
    row = _state_row(joints)
    assert row["hand_x_mm"] == 12.5
    assert not any(column.startswith("q_") for column in row)


def test_a_joint_name_a_column_cannot_hold_is_cleaned_into_one() -> None:
    arm = dataclasses.replace(
        robot_description("scara_604s"),
        joints=("joint-1", "elbow 2", "joint3_quill", "joint4_roll"),
    )
    assert joint_columns(arm)[:2] == ("q_joint_1_rad", "q_elbow_2_rad")


def test_a_robot_the_bench_does_not_describe_runs_and_logs_no_joints(tmp_path: Path) -> None:
    out = tmp_path / "run"
    argv = ["run", "paper-static", "--lockstep", "--set", 'run.driver="loopback"']
    argv += ["--set", 'plant.robot="a_cell_arm"', "--set", "run.duration_s=0.5"]
    assert main([*argv, "--out", str(out), "--no-figures", "--no-progress"]) in (0, 1)
    header = (out / "run.csv").read_text().splitlines()[0].split(",")
    assert "hand_x_mm" in header
    assert not any(name.startswith("q_") for name in header)


def test_the_logged_hand_and_joints_are_the_plant_s_own(tmp_path: Path) -> None:
    """A sim run's ``hand_*_mm`` project onto the true hand px, and its joint columns put
    the robot's marker at ``hand_*_mm`` (PyBullet's forward kinematics)."""
    out = tmp_path / "run"
    argv = ["run", "paper-static", "--lockstep", "--set", "run.duration_s=1.0"]
    assert main([*argv, "--out", str(out), "--no-figures", "--no-progress"]) in (0, 1)
    log = read_run_log(out / "run.csv")
    scenario, _ = load_scenario("paper-static")
    hands_mm = np.stack([log[f"hand_{axis}_mm"] for axis in "xyz"], axis=1)
    true_px = np.stack([log["true_hand_x_px"], log["true_hand_y_px"]], axis=1)
    assert_allclose(scenario.plant.camera_model().project_mm(hands_mm), true_px, atol=1e-9)
    robot = robot_description("scara_604s")
    world = RobotWorld(robot, 1 / 240, gravity=False)
    try:
        for k in range(0, len(hands_mm), 17):
            world.set_joint_positions([log[c][k] for c in joint_columns(robot)])
            assert_allclose(np.array(world.hand_point_m()) * 1e3, hands_mm[k], atol=1e-6)
    finally:
        world.close()
