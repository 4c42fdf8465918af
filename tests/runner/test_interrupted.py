"""A run interrupted by Ctrl-C or by a crash keeps its samples and still gets a summary."""

from pathlib import Path

import pytest

from hil_bench.runner import EyeHandController, run_scenario
from hil_bench.scenarios import load_scenario
from hil_bench.telemetry import read_run_log, read_run_meta


def _fail_at_tick(monkeypatch: pytest.MonkeyPatch, tick_index: int, error: BaseException) -> None:
    original = EyeHandController.control

    def control(self, obs, tick):  # type: ignore[no-untyped-def]
        if tick.index == tick_index:
            raise error
        return original(self, obs, tick)

    monkeypatch.setattr(EyeHandController, "control", control)


def test_ctrl_c_keeps_every_sample_and_writes_the_summary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _fail_at_tick(monkeypatch, 50, KeyboardInterrupt())
    scenario, _ = load_scenario("paper-static")
    result = run_scenario(scenario, tmp_path, figures=False)
    assert result.reason == "interrupted"
    assert len(read_run_log(result.log_path)["sample"]) == 50
    assert result.summary.samples == 50
    assert read_run_meta(tmp_path)["stop_reason"] == "interrupted"


def test_a_crash_keeps_the_samples_writes_the_summary_and_propagates(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _fail_at_tick(monkeypatch, 30, RuntimeError("boom"))
    scenario, _ = load_scenario("paper-static")
    with pytest.raises(RuntimeError, match="boom"):
        run_scenario(scenario, tmp_path, figures=False)
    assert len(read_run_log(tmp_path / "run.csv")["sample"]) == 30
    meta = read_run_meta(tmp_path)
    assert meta["stop_reason"] == "error"
    assert meta["summary"]["samples"] == 30
