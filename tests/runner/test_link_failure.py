"""A run whose link fails mid-way: the supervisor stops it (link_lost), the driver ends
CLOSED, the samples are kept."""

from __future__ import annotations

from pathlib import Path

import pytest

from drivers.base import Driver
from drivers.lifecycle import DriverState
from drivers.loopback import LoopbackDriver
from drivers.types import Observation
from hil_bench.errors import LinkError
from hil_bench.runner import run_scenario
from hil_bench.scenarios import load_scenario
from hil_bench.telemetry import read_run_log, read_run_meta
from hil_bench.telemetry.verdicts import EXIT_SUPERVISOR


def test_a_link_that_fails_mid_run_ends_the_run_and_closes_the_driver(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    seen: list[Driver] = []
    original = LoopbackDriver._read

    def read(self: LoopbackDriver) -> Observation:
        seen.append(self)
        if len(seen) == 21:
            raise LinkError("the plant server 127.0.0.1:5000 is down: reset by peer")
        return original(self)

    monkeypatch.setattr(LoopbackDriver, "_read", read)
    scenario, _ = load_scenario("paper-static", ['run.driver="loopback"'])
    result = run_scenario(scenario, tmp_path, figures=False)
    assert result.reason == "supervisor"
    assert result.exit_code == EXIT_SUPERVISOR
    assert result.stop is not None
    assert result.stop.reason == "link_lost"
    assert "127.0.0.1:5000 is down" in result.stop.message
    driver = seen[-1]
    assert driver.state is DriverState.CLOSED  # ERROR, then close(): deactivated and closed
    assert driver.stats.errors == 1
    assert len(read_run_log(tmp_path / "run.csv")["sample"]) == 20
    meta = read_run_meta(tmp_path)
    assert meta["stop_reason"] == "supervisor"
    assert meta["supervisor"]["reason"] == "link_lost"
