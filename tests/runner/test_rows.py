"""Run-log rows: where the logged truth and the robot's state come from."""

from __future__ import annotations

import math

import pytest

from drivers.types import Observation, RobotState, Truth
from hil_bench.adrc.presets import controller_preset
from hil_bench.controllers import AxisPairing
from hil_bench.controllers.adrc_law import AdrcLaw
from hil_bench.runner.controller import EyeHandController
from hil_bench.runner.rows import RowBuilder, joint_columns, run_log_columns
from hil_bench.runtime.loop import Tick, TickOutcome
from hil_bench.runtime.timing import TickTiming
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
    assert run_log_columns(robot_description("scara_604s"))[-4:] == (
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
