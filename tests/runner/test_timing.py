"""Issue 6's acceptance: injected latency, drops and a frozen camera, measured exactly."""

from pathlib import Path

import numpy as np
import pytest

from hil_bench.sweep import parse_vary, run_sweep
from hil_bench.telemetry import read_run_log
from hil_bench.telemetry.timing_report import timing_report, write_timing_report
from tests.runner.conftest import run_shipped

PERIOD_S = 0.02


@pytest.mark.parametrize(
    ("faults", "samples"),
    [
        (("faults.camera_latency=3",), 3),
        (("faults.command_latency=2",), 2),
        (('faults.camera_latency="40ms"', "faults.command_latency=1"), 3),
    ],
)
def test_an_injected_latency_of_k_samples_is_measured_as_exactly_k(
    tmp_path: Path, faults: tuple[str, ...], samples: int
) -> None:
    result, columns = run_shipped("paper-static", tmp_path, (*faults, "run.duration_s=4"))
    e2e = columns["e2e_latency_s"]
    # the approach's commands (the probe's first moves go out before k frames exist)
    measured = e2e[np.isfinite(e2e) & (columns["sample"] >= 0)]
    assert measured.size > 150
    np.testing.assert_allclose(measured / PERIOD_S, samples, atol=1e-9)
    report = timing_report(columns, PERIOD_S, result.counts)
    assert report.distributions["e2e_latency_samples"].max == pytest.approx(samples)


def test_with_10_percent_command_drops_the_run_converges_and_every_drop_is_counted(
    tmp_path: Path,
) -> None:
    # a watchdog that outlasts the longest run of drops (the default 48 ms stops the
    # robot after two lost commands in a row, as it would on a real cell)
    overrides = ("faults.command_drop_rate=0.1", "plant.watchdog_ms=200")
    result, columns = run_shipped("paper-static", tmp_path, overrides)
    assert result.summary.samples_to_settle is not None
    injected = result.counts["injected"]["commands_dropped"]
    assert 40 < injected < 90  # about 10 % of 600
    # a dropped command is measured as lost once a later one is seen applied; command k is
    # seen at read k + 1, so the run's end hides the drops after the last one seen applied:
    # all of last+1 .. n-2 were dropped, and command n-1 cannot be seen either way
    last = int(np.nanmax(columns["applied_seq"]))
    lost = result.counts["lost_commands"]
    n = result.counts["commands_sent"]
    assert injected - lost in (n - 2 - last, n - 1 - last)
    report = timing_report(columns, PERIOD_S, result.counts)
    assert report.counts["lost_commands_logged"] == lost
    written = write_timing_report(report, tmp_path, plot=True)
    assert [p.name for p in written] == ["timing.json", "timing_report.png"]


def test_a_frozen_camera_is_seen_as_stale_the_controller_holds_and_recovers(
    tmp_path: Path,
) -> None:
    result, columns = run_shipped(
        "paper-static", tmp_path, ("faults.freeze=[{start = 100, length = 5}]",)
    )
    assert result.counts["stale_observations"] == 5
    assert result.counts["injected"]["frozen_reads"] == 5
    stale = columns["stale"] == 1
    sample = columns["sample"]
    np.testing.assert_array_equal(sample[stale], np.arange(100, 105))  # of the approach
    # the documented policy ("zero"): zero velocity while the camera is frozen
    np.testing.assert_array_equal(columns["cmd_vx_mm_s"][stale], 0.0)
    np.testing.assert_array_equal(columns["cmd_vy_mm_s"][stale], 0.0)
    vx = columns["cmd_vx_mm_s"]
    assert np.all(np.abs(vx[(sample >= 95) & (sample < 100)]) > 1.0)  # moving before
    assert np.all(np.abs(vx[(sample >= 105) & (sample < 110)]) > 1.0)  # and moving again
    assert result.summary.samples_to_settle is not None  # and it still converges


def test_a_latency_sweep_writes_the_table_and_plot_and_worsens_with_latency(
    tmp_path: Path,
) -> None:
    rows = run_sweep(
        "paper-static", [parse_vary("latency=0,40,80ms")], tmp_path, jobs=2, progress=False
    )
    assert (tmp_path / "sweep.csv").read_text().startswith("latency,samples_to_threshold")
    assert (tmp_path / "sweep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [r["latency"] for r in rows] == ["0ms", "40ms", "80ms"]
    assert all(r["settled"] for r in rows)
    # the steady error and the peak control grow with the latency (docs/timing.md
    # explains why the IAE does not: the delayed error keeps the approach faster)
    tail = [r["mean_error_tail_px"] for r in rows]
    peak = [r["peak_control_mm_s"] for r in rows]
    assert tail == sorted(tail)
    assert peak == sorted(peak)
    assert [r["e2e_latency_p50_ms"] for r in rows] == pytest.approx([0.0, 40.0, 80.0])
    samples = read_run_log(Path(rows[2]["out_dir"]) / "run.csv")["sample"]
    assert np.count_nonzero(samples >= 0) == 600  # the approach's 12 s, after the probe


def test_with_the_default_watchdog_lost_commands_stop_the_sim_robot(tmp_path: Path) -> None:
    result, _ = run_shipped("paper-static", tmp_path, ("faults.command_drop_rate=0.3",))
    assert result.reason == "supervisor"
    assert result.stop is not None
    assert result.stop.reason == "watchdog_stop"
