"""The baselines on the bench, with the committed tuning: each converges on
``paper-static``, and the calibrated reference gets there first (a sanity check)."""

from __future__ import annotations

from pathlib import Path

import pytest

from hil_bench.compare import CASES, TUNED_FILE, load_controllers, run_cell

CALIBRATION_FREE = "adrc,adrc_tuned,ladrc,pid,broyden,broyden_dynamic,kalman"


@pytest.fixture(scope="module")
def static_rows(tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict]:
    out = tmp_path_factory.mktemp("baselines")
    entries = load_controllers(f"{CALIBRATION_FREE},true_jacobian", TUNED_FILE)
    return {e.name: run_cell(CASES["static"], e, 1, str(out / e.name)) for e in entries}


@pytest.mark.parametrize("name", [*CALIBRATION_FREE.split(","), "true_jacobian"])
def test_each_controller_converges_on_paper_static_with_its_tuned_gains(
    static_rows: dict[str, dict], name: str
) -> None:
    row = static_rows[name]
    assert row["success"], row["failure"]
    assert row["tail_rms_px"] < 1.5


def test_the_calibrated_reference_reaches_the_threshold_before_every_other(
    static_rows: dict[str, dict],
) -> None:
    reference = static_rows["true_jacobian"]["samples_to_threshold"]
    for name in CALIBRATION_FREE.split(","):
        assert reference < static_rows[name]["samples_to_threshold"], name


def test_a_baseline_run_logs_its_jacobian_estimate_beside_the_true_one(
    static_rows: dict[str, dict],
) -> None:
    from hil_bench.telemetry import read_run_log

    columns = read_run_log(Path(static_rows["kalman"]["out_dir"]) / "run.csv")
    approach = columns["sample"] >= 0
    estimate = columns["jhat_xx_px_per_mm"][approach]
    truth = columns["true_j_xx_px_per_mm"][approach]
    assert abs(estimate[-1] - truth[-1]) < 0.1 * truth[-1]
