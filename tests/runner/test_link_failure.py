"""A run whose link fails mid-way: the error propagates, the driver ends CLOSED, samples kept."""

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
    with pytest.raises(LinkError, match=r"127\.0\.0\.1:5000 is down"):
        run_scenario(scenario, tmp_path, figures=False)
    driver = seen[-1]
    assert driver.state is DriverState.CLOSED  # ERROR, then close(): deactivated and closed
    assert driver.stats.errors == 1
    assert len(read_run_log(tmp_path / "run.csv")["sample"]) == 20
    assert read_run_meta(tmp_path)["stop_reason"] == "error"
