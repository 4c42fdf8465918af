"""Issue 4's acceptance: the paper's three scenarios, lockstep and seeded."""

import math
from pathlib import Path

import numpy as np

from hil_bench.runner import RunResult
from hil_bench.telemetry import RUN_LOG_COLUMNS
from tests.runner.conftest import TIMING_COLUMNS, run_shipped


def _tail_mean(columns: dict, seconds: float) -> float:
    t = columns["t_s"]
    return float(np.mean(columns["true_error_px"][t >= t[-1] - seconds + 1e-9]))


def test_paper_static_analytic_settles_and_holds(static_analytic: tuple[RunResult, dict]) -> None:
    result, columns = static_analytic
    summary = result.summary
    assert summary.samples_to_settle is not None  # inside 10 px from then to the end
    assert summary.samples_to_settle * 0.02 < 8.0
    assert _tail_mean(columns, 2.0) < 2.0
    assert result.figures  # Figs. 2-4 written


def test_paper_static_rendered_matches_analytic_within_1px(
    static_analytic: tuple[RunResult, dict], static_rendered: tuple[RunResult, dict]
) -> None:
    (analytic, a_cols), (rendered, r_cols) = static_analytic, static_rendered
    assert rendered.summary.samples_to_settle is not None
    assert _tail_mean(r_cols, 2.0) < 2.0
    # the same noise in both modes: the measured hand differs only by rendering + detection
    assert abs(_tail_mean(r_cols, 2.0) - _tail_mean(a_cols, 2.0)) < 1.0
    assert abs(rendered.summary.final_error_px - analytic.summary.final_error_px) < 1.0


def test_paper_circle_tracks_the_moving_target(tmp_path: Path) -> None:
    _, columns = run_shipped("paper-circle", tmp_path)
    t = columns["t_s"]
    steady = t >= 10.0
    rms_x = math.sqrt(np.mean((columns["true_hand_x_px"] - columns["ref_x_px"])[steady] ** 2))
    rms_y = math.sqrt(np.mean((columns["true_hand_y_px"] - columns["ref_y_px"])[steady] ** 2))
    # Table I lags a target moving at 30 px/s by about 17 px (TD + NLSEF, docs/reproduction.md)
    assert rms_x < 20.0
    assert rms_y < 20.0
    assert float(np.max(columns["true_error_px"][steady])) < 25.0


def test_paper_experiment_ends_inside_the_threshold(tmp_path: Path) -> None:
    result, columns = run_shipped("paper-experiment", tmp_path)
    assert result.reason == "stop_condition"
    assert columns["error_px"][-1] < 10.0
    assert result.summary.samples_to_threshold is not None
    assert result.summary.samples_to_threshold < 80
    # the target jumped at sample 10 of the approach, as in Fig. 8 (the probe's samples,
    # before sample 0, see it where it starts)
    before = columns["sample"] < 10
    assert columns["sample"][0] < 0
    np.testing.assert_allclose(columns["ref_x_px"][before], 113.0, atol=1e-6)
    np.testing.assert_allclose(columns["ref_x_px"][~before], 184.0, atol=1e-6)


def test_the_same_scenario_and_seed_give_identical_logs(
    tmp_path: Path, static_analytic: tuple[RunResult, dict]
) -> None:
    _, first = static_analytic
    _, second = run_shipped("paper-static", tmp_path)
    for name in RUN_LOG_COLUMNS:
        if name in TIMING_COLUMNS:  # wall-clock measurements differ run to run by nature
            continue
        np.testing.assert_array_equal(first[name], second[name], err_msg=name)


def test_another_seed_gives_another_log(
    tmp_path: Path, static_analytic: tuple[RunResult, dict]
) -> None:
    _, first = static_analytic
    _, other = run_shipped("paper-static", tmp_path, ("run.seed=2", "run.duration_s=1.0"))
    n = len(other["sample"])
    assert not np.array_equal(first["hand_x_px"][:n], other["hand_x_px"])


def test_paper_experiment_rendered_stops_within_a_sample_or_two_of_analytic(
    tmp_path: Path,
) -> None:
    # the hand marker ends on the target's edge: the target must not be pulled off
    # its centre by the notch the marker cuts (hil_bench/vision/detect.py)
    analytic, _ = run_shipped("paper-experiment", tmp_path / "a")
    rendered, columns = run_shipped("paper-experiment", tmp_path / "r", ("run.mode=rendered",))
    assert rendered.reason == "stop_condition"
    assert abs(len(columns["sample"]) - analytic.summary.samples) <= 2
