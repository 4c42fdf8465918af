"""Verdicts: each [expect] criterion measured against its limit, and the exit codes."""

from __future__ import annotations

from pathlib import Path

import pytest

from hil_bench.telemetry.verdicts import (
    EXIT_EXPECTATION,
    EXIT_INTERRUPTED,
    EXIT_PASS,
    EXIT_SUPERVISOR,
    Verdict,
    exit_code,
    format_verdicts,
)
from tests.runner.conftest import run_shipped


def test_a_scenario_that_meets_its_expectations_exits_0(tmp_path: Path) -> None:
    result, _ = run_shipped("paper-static", tmp_path)
    assert result.exit_code == EXIT_PASS
    assert [v.name for v in result.verdicts] == [
        "settle_samples",
        "final_error_px",
        "tail_rms_px",
        "overshoot_px",
        "peak_control_mm_s",
        "stale_ticks",
    ]
    assert all(v.passed for v in result.verdicts)


def test_one_missed_criterion_exits_1_and_is_named(tmp_path: Path) -> None:
    result, _ = run_shipped("paper-static", tmp_path, ("expect.settle_samples=200",))
    assert result.exit_code == EXIT_EXPECTATION
    failed = [v for v in result.verdicts if not v.passed]
    assert [v.name for v in failed] == ["settle_samples"]
    assert failed[0].measured == 216
    assert "verdict: FAIL (settle_samples)" in format_verdicts(result.verdicts)


def test_a_criterion_the_run_cannot_measure_fails_saying_so(tmp_path: Path) -> None:
    # paper-circle never enters 10 px: "settled" cannot be measured
    result, _ = run_shipped(
        "paper-circle", tmp_path, ("run.duration_s=2", "expect.settle_samples=100")
    )
    verdict = next(v for v in result.verdicts if v.name == "settle_samples")
    assert verdict.measured is None
    assert not verdict.passed
    assert "not measured" in verdict.line()


def test_an_unknown_criterion_is_refused_naming_it() -> None:
    from hil_bench.errors import ScenarioError
    from hil_bench.scenarios import load_scenario

    with pytest.raises(ScenarioError, match="expect"):
        load_scenario("paper-static", ["expect.settle_time=3"])


@pytest.mark.parametrize(
    ("reason", "passed", "code"),
    [
        ("duration", True, EXIT_PASS),
        ("stop_condition", True, EXIT_PASS),
        ("duration", False, EXIT_EXPECTATION),
        ("supervisor", True, EXIT_SUPERVISOR),
        ("interrupted", True, EXIT_INTERRUPTED),
    ],
)
def test_exit_codes_are_the_documented_ones(reason: str, passed: bool, code: int) -> None:
    verdicts = [Verdict("final_error_px", 1.0, 2.0 if passed else 0.5, "px", passed)]
    assert exit_code(reason, verdicts) == code
