"""Summary numbers on synthetic runs whose answers are known in closed form."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hil_bench.errors import ConfigError
from hil_bench.telemetry import format_summary, summarize_run, summary_to_dict

H_S = 0.01  # sampling period of the synthetic runs
E0_PX = 100.0  # initial error
TAU_S = 1.0  # time constant of the decay
N = 1001  # samples 0..1000, t = 0..10 s


def _decay_run() -> dict[str, np.ndarray]:
    """Hand approaching a static target along x: e(k) = E0 exp(-k h / tau)."""
    k = np.arange(N)
    t_s = k * H_S
    error = E0_PX * np.exp(-t_s / TAU_S)
    return {
        "sample": k,
        "t_s": t_s,
        "ref_x_px": np.full(N, 200.0),
        "ref_y_px": np.full(N, -100.0),
        "hand_x_px": 200.0 - error,
        "hand_y_px": np.full(N, -100.0),
        "error_px": error,
        "true_error_px": np.full(N, np.nan),  # blank ground truth: measured is used
    }


def test_exponential_decay_numbers() -> None:
    summary = summarize_run(_decay_run(), threshold_px=10.0, tail_s=2.0)
    assert summary.error_source == "measured"
    assert summary.samples == N
    assert_allclose(summary.duration_s, 10.0, rtol=1e-12)
    # first k with 100 exp(-0.01 k) < 10: k > 100 ln 10 = 230.26 -> 231
    assert summary.samples_to_threshold == 231
    assert summary.samples_to_settle == 231  # monotone decay: never leaves again
    assert_allclose(summary.time_to_threshold_s, 2.31, rtol=1e-12)
    assert_allclose(summary.final_error_px, E0_PX * math.exp(-10.0), rtol=1e-12)
    # IAE: integral of E0 exp(-t/tau) over [0, 10]; trapezoid error ~ h^2/(12 tau^2)
    assert_allclose(summary.iae_px_s, E0_PX * TAU_S * (1 - math.exp(-10.0)), rtol=1e-4)
    # RMS over all samples: geometric series with ratio r = exp(-2h)
    r = math.exp(-2 * H_S)
    assert_allclose(summary.rms_error_px, E0_PX * math.sqrt((1 - r**N) / (N * (1 - r))), rtol=1e-12)
    # tail window t >= 8 s: samples 800..1000 (201 of them)
    q = math.exp(-H_S)
    tail_mean = E0_PX * q**800 * (1 - q**201) / (1 - q) / 201
    tail_rms = E0_PX * math.sqrt(r**800 * (1 - r**201) / (1 - r) / 201)
    assert_allclose(summary.mean_error_tail_px, tail_mean, rtol=1e-10)
    assert_allclose(summary.rms_error_tail_px, tail_rms, rtol=1e-10)
    assert_allclose(summary.steady_rms_x_px, tail_rms, rtol=1e-10)
    assert_allclose(summary.steady_rms_y_px, 0.0, atol=1e-12)


def test_true_error_is_preferred_where_logged() -> None:
    run = _decay_run()
    run["true_error_px"] = run["error_px"] / 2
    run["true_ref_x_px"], run["true_ref_y_px"] = run["ref_x_px"], run["ref_y_px"]
    run["true_hand_x_px"] = run["ref_x_px"] - run["true_error_px"]
    run["true_hand_y_px"] = run["hand_y_px"]
    summary = summarize_run(run, threshold_px=10.0)
    assert summary.error_source == "true"
    # 50 exp(-0.01 k) < 10: k > 100 ln 5 = 160.94 -> 161
    assert summary.samples_to_threshold == 161
    assert_allclose(summary.iae_px_s, 50.0 * (1 - math.exp(-10.0)), rtol=1e-4)
    assert_allclose(summary.steady_rms_x_px, summary.rms_error_tail_px, rtol=1e-12)


def test_first_entry_and_settling_differ_when_the_error_leaves_again() -> None:
    error = np.array([20.0, 8.0, 12.0, 9.0, 5.0, 3.0])
    run = {"sample": np.arange(6) + 100, "t_s": np.arange(6) * 0.5, "error_px": error}
    summary = summarize_run(run, threshold_px=10.0)
    assert summary.samples_to_threshold == 101  # the sample column's number, not the index
    assert summary.samples_to_settle == 103
    assert_allclose(summary.time_to_threshold_s, 0.5)
    # trapezoid by hand: 0.5 * sum of pairwise means
    assert_allclose(summary.iae_px_s, 0.5 * (14 + 10 + 10.5 + 7 + 4))


def test_the_probe_s_negative_samples_are_left_out_of_the_approach_s_figures() -> None:
    # the probe's rows (samples -3..-1) pass inside the threshold and end far away: none
    # of that is the approach's first entry, settling, final or RMS error
    error = np.array([5.0, 4.0, 300.0, 20.0, 8.0, 12.0, 9.0, 5.0, 3.0])
    sample = np.arange(9) - 3
    run = {"sample": sample, "t_s": sample * 0.5, "error_px": error}
    summary = summarize_run(run, threshold_px=10.0, tail_s=1.0)
    assert summary.samples == 9
    assert summary.probe_samples == 3
    assert summary.samples_to_threshold == 1
    assert summary.samples_to_settle == 3
    assert_allclose(summary.rms_error_px, np.sqrt(np.mean(error[3:] ** 2)))
    assert_allclose(summary.rms_error_tail_px, np.sqrt(np.mean(error[-3:] ** 2)))
    assert_allclose(summary.iae_px_s, 0.5 * (14 + 10 + 10.5 + 7 + 4))
    assert "(3 of them the probe's, before sample 0)" in format_summary(summary)


def test_never_inside_gives_none_and_leaving_at_the_end_gives_no_settle() -> None:
    run = {"t_s": np.arange(4) * 0.1, "error_px": np.array([30.0, 5.0, 20.0, 15.0])}
    summary = summarize_run(run, threshold_px=10.0)
    assert summary.samples_to_threshold == 1  # index when there is no sample column
    assert summary.samples_to_settle is None
    never = summarize_run(run, threshold_px=1.0)
    assert never.samples_to_threshold is None
    assert never.time_to_threshold_s is None


def test_per_axis_steady_rms_over_a_chosen_window() -> None:
    n = 400
    t_s = np.arange(n) * 0.05
    ref_x, ref_y = 150 * np.sin(t_s / 5), 150 * np.cos(t_s / 5)
    lag_y = np.where(np.arange(n) % 2 == 0, 4.0, -4.0)
    run = {
        "t_s": t_s,
        "ref_x_px": ref_x,
        "ref_y_px": ref_y,
        "hand_x_px": ref_x - 3.0,
        "hand_y_px": ref_y - lag_y,
        "error_px": np.hypot(3.0, lag_y),
    }
    run["hand_x_px"][:100] = 0.0  # transient before the steady window
    summary = summarize_run(run, threshold_px=10.0, steady_from_s=5.0)
    assert_allclose(summary.steady_rms_x_px, 3.0, rtol=1e-12)
    assert_allclose(summary.steady_rms_y_px, 4.0, rtol=1e-12)


def test_control_timing_and_overrun_numbers() -> None:
    n = 100
    period_error_s = np.arange(n) * 1e-6  # 0..99 us
    period_error_s[1::2] *= -1  # the sign does not count
    run = {
        "t_s": np.arange(n) * 0.02,
        "error_px": np.ones(n),
        "u_x_mm_s": np.linspace(0, 100, n),
        "u_y_mm_s": np.where(np.arange(n) == 7, -250.0, 1.0),
        "cmd_vx_mm_s": np.full(n, 3.0),
        "cmd_vy_mm_s": np.full(n, 4.0),
        "cmd_vz_mm_s": np.full(n, np.nan),
        "period_s": 0.02 + np.abs(period_error_s),
        "period_error_s": period_error_s,
        "overrun": (np.arange(n) % 10 == 0).astype(np.int64),
        "t_control_s": np.full(n, 30e-6),
        "latency_s": np.full(n, np.nan),
    }
    run["period_s"][0] = np.nan  # the first tick has no period
    summary = summarize_run(run, threshold_px=10.0)
    assert_allclose(summary.peak_control_mm_s, 250.0)
    assert_allclose(summary.peak_command_speed_mm_s, 5.0)
    assert_allclose(summary.period_error_p50_us, 49.5, rtol=1e-9)
    assert_allclose(summary.period_error_p99_us, 98.01, rtol=1e-9)
    assert_allclose(summary.period_error_max_us, 99.0, rtol=1e-9)
    assert_allclose(summary.period_max_us, 20099.0, rtol=1e-9)
    assert_allclose(summary.period_p50_us, 20050.0, rtol=1e-9)  # samples 1..99
    assert summary.overruns == 10
    assert_allclose(summary.stage_p99_us["control"], 30.0, rtol=1e-9)
    assert summary.stage_p99_us["acquire"] is None
    assert summary.latency_p50_us is None


def test_missing_columns_give_none_not_errors() -> None:
    summary = summarize_run({"sample": np.arange(3)}, threshold_px=5.0)
    assert summary.error_source == "none"
    assert summary.samples_to_threshold is None
    assert summary.iae_px_s is None
    assert summary.overruns is None
    text = format_summary(summary)
    assert "n/a" in text


def test_bad_arguments_are_refused() -> None:
    with pytest.raises(ConfigError, match="threshold_px"):
        summarize_run({"error_px": np.ones(3)}, threshold_px=0.0)
    with pytest.raises(ConfigError, match="unequal"):
        summarize_run({"error_px": np.ones(3), "t_s": np.ones(4)}, threshold_px=1.0)


def test_dict_is_json_ready_and_text_names_the_key_numbers() -> None:
    summary = summarize_run(_decay_run(), threshold_px=10.0)
    data = summary_to_dict(summary)
    assert json.loads(json.dumps(data, allow_nan=False)) == data
    assert data["samples_to_threshold"] == 231
    text = format_summary(summary)
    assert "samples to threshold (10 px, first entry, measured) 231" in text
    assert "error (measured): final" in text  # every error line names its source
    assert "IAE" in text


def test_a_simulated_run_also_reports_the_measured_error_like_for_like() -> None:
    columns = dict(_decay_run())
    columns["true_error_px"] = np.asarray(columns["error_px"]) * 0.5
    summary = summarize_run(columns, threshold_px=10.0)
    assert summary.error_source == "true"
    assert summary.measured_final_error_px == pytest.approx(float(columns["error_px"][-1]))
    text = format_summary(summary)
    assert "error (true): final" in text
    assert "error (measured, as the controller saw it): final" in text
