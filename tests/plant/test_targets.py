"""Target paths, and the plant putting the target's image where the path says."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hil_bench.errors import ConfigError
from hil_bench.plant import Plant
from hil_bench.plant.targets import (
    CircleTarget,
    JumpTarget,
    StartingAt,
    StaticTarget,
    read_csv_path,
)

PERIOD_S = 4.0 / 240.0


def test_circle_follows_eq_42() -> None:
    circle = CircleTarget()
    for t_s in (0.0, 1.3, 7.9):
        assert_allclose(
            circle.image_px(t_s, 0), [150 * np.sin(t_s / 5), 150 * np.cos(t_s / 5)], atol=1e-12
        )


def test_a_path_started_late_holds_its_start_then_runs_on_its_own_clock() -> None:
    # a scenario's target starts with the approach, after the probe's 65 ticks
    late = StartingAt(JumpTarget(), start_s=1.3)
    assert_allclose(late.image_px(0.0, 0), [113.0, 108.0])
    assert_allclose(late.image_px(1.3, 65), [113.0, 108.0])  # its sample 0: the plant's 65
    assert_allclose(late.image_px(1.3 + 9 * 0.02, 65 + 9), [113.0, 108.0])
    assert_allclose(late.image_px(1.3 + 10 * 0.02, 65 + 10), [184.0, 212.0])
    # a plant counting servo cycles (real time): its samples count on from the start time
    servo = StartingAt(JumpTarget(), start_s=1.3)
    assert_allclose(servo.image_px(1.30, 81), [113.0, 108.0])
    assert_allclose(servo.image_px(1.46, 91), [184.0, 212.0])
    circle = StartingAt(CircleTarget(), start_s=1.3)
    assert_allclose(circle.image_px(0.5, 25), [0.0, 150.0], atol=1e-12)  # held at (0, 150)
    assert_allclose(circle.image_px(1.3 + 2.0, 165), CircleTarget().image_px(2.0, 100))


def test_jumps_follow_fig_8() -> None:
    jumps = JumpTarget()
    assert_allclose(jumps.image_px(0.0, 0), [113.0, 108.0])
    assert_allclose(jumps.image_px(0.0, 9), [113.0, 108.0])
    assert_allclose(jumps.image_px(0.0, 10), [184.0, 212.0])


def test_csv_path_interpolates_in_time_and_holds_by_sample(tmp_path: Path) -> None:
    timed = tmp_path / "timed.csv"
    timed.write_text("t_s,x_px,y_px\n0,0,0\n2,100,-50\n", encoding="utf-8")
    assert_allclose(read_csv_path(timed).image_px(1.0, 0), [50.0, -25.0])
    assert_allclose(read_csv_path(timed).image_px(9.0, 0), [100.0, -50.0])
    sampled = tmp_path / "sampled.csv"
    sampled.write_text("sample,x_px,y_px\n0,1,2\n5,3,4\n", encoding="utf-8")
    assert_allclose(read_csv_path(sampled).image_px(0.0, 4), [1.0, 2.0])
    assert_allclose(read_csv_path(sampled).image_px(0.0, 5), [3.0, 4.0])


def test_csv_without_position_columns_is_a_config_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("t_s,u,v\n0,0,0\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="x_px"):
        read_csv_path(bad)


def test_plant_puts_circle_target_image_on_the_path(plant: Plant) -> None:
    plant.set_target_path(CircleTarget())
    plant.reset_hand_mm([100.0, -250.0, 0.0])
    for _ in range(20):
        np.array(plant.apply_velocity([0.0, 0.0, 0.0], PERIOD_S))
    expected = CircleTarget().image_px(plant.time_s, plant.sample_index)
    assert_allclose(plant.target_image_px(), expected, atol=1e-9)
    assert_allclose(plant.target_position_mm()[2], 0.0, atol=1e-9)


def test_plant_jumps_target_at_sample_10(plant: Plant) -> None:
    plant.set_target_path(JumpTarget())
    plant.reset_hand_mm([100.0, -250.0, 0.0])
    seen = []
    for _ in range(11):
        seen.append(plant.observe("analytic").target_px)
        np.array(plant.apply_velocity([0.0, 0.0, 0.0], PERIOD_S))
    assert_allclose(seen[9], [113.0, 108.0], atol=1e-9)
    assert_allclose(seen[10], [184.0, 212.0], atol=1e-9)


def test_a_target_outside_the_image_is_not_found_and_the_hand_still_is(plant: Plant) -> None:
    plant.reset_hand_mm([100.0, -250.0, 0.0])
    plant.set_target_path(StaticTarget((350.0, 0.0)))
    seen = plant.observe("analytic")
    assert seen.target_px is None
    assert seen.hand_px is not None
    plant.set_target_path(StaticTarget((0.0, 0.0)))
