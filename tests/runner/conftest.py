"""Shared runs of the shipped scenarios (each run once per test session)."""

from pathlib import Path

import pytest

from hil_bench.runner import RunResult, run_scenario
from hil_bench.scenarios import load_scenario
from hil_bench.telemetry import read_run_log

#: the run-log columns the wall clock fills: they differ from run to run by nature
TIMING_COLUMNS = {
    "t_acquire_s",
    "t_detect_s",
    "t_control_s",
    "t_send_s",
    "period_s",
    "period_error_s",
    "overrun",
    "latency_s",
}


def run_shipped(
    name: str, out: Path, overrides: tuple[str, ...] = (), figures: bool = False
) -> tuple[RunResult, dict]:
    scenario, path = load_scenario(name, overrides)
    result = run_scenario(scenario, out, base_dir=path.parent, figures=figures)
    return result, read_run_log(result.log_path)


@pytest.fixture(scope="session")
def static_analytic(tmp_path_factory: pytest.TempPathFactory) -> tuple[RunResult, dict]:
    return run_shipped("paper-static", tmp_path_factory.mktemp("static-analytic"), figures=True)


@pytest.fixture(scope="session")
def static_rendered(tmp_path_factory: pytest.TempPathFactory) -> tuple[RunResult, dict]:
    return run_shipped(
        "paper-static", tmp_path_factory.mktemp("static-rendered"), ("run.mode=rendered",)
    )
