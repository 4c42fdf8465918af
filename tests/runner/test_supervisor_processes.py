"""The supervisor against real plant processes killed (SIGKILL) or stopped (SIGSTOP),
over the socket and over CAN via python-can-remote. Real time, so bounded in wall time:
each run is stopped by the supervisor about a second after the fault."""

from __future__ import annotations

import os
import signal
import threading
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hil_bench.runner import RunResult, run_scenario
from hil_bench.runtime.loop import DetectFn, TickOutcome
from hil_bench.scenarios import load_scenario
from hil_bench.telemetry import Cell, read_run_log
from hil_bench.telemetry.verdicts import EXIT_SUPERVISOR
from tests.drivers.socket.test_plant_process import PlantProcess

FAULT_AFTER_S = 1.0
FAULT_AT_TICK = round(FAULT_AFTER_S / 0.02)


class _FaultAtTick:
    """A run hook (the recorder's) that sets off ``fault`` on a thread when the loop has
    taken :data:`FAULT_AT_TICK` ticks: a second into the loop, however long the run's
    start took on a loaded machine."""

    def __init__(self, fault: Callable[[], None]) -> None:
        self._fault = fault
        self._ticks = 0
        self.thread: threading.Thread | None = None

    def open(self, run_dir: Path, *, lockstep: bool = False) -> dict[str, Any]:
        return {}

    def tick(self, outcome: TickOutcome, row: Mapping[str, Cell]) -> None:
        self._ticks += 1
        if self._ticks == FAULT_AT_TICK:
            self.thread = threading.Thread(target=self._fault, daemon=True)
            self.thread.start()

    def detect_stage(self, detect: DetectFn) -> DetectFn:
        return detect

    def stopped(self, reason: str, message: str) -> None:
        pass

    def loop_ended(self) -> None:
        pass


def _run_with_fault(uri: str, fault: Callable[[], None], tmp_path: Path) -> RunResult:
    scenario, path = load_scenario(
        "paper-static",
        [
            f"run.driver={uri!r}".replace("'", '"'),
            'run.time_mode="realtime"',
            "run.duration_s=20",
            "expect={}",
        ],
    )
    hook = _FaultAtTick(fault)
    result = run_scenario(scenario, tmp_path, base_dir=path.parent, figures=False, recorder=hook)
    assert hook.thread is not None
    hook.thread.join(timeout=5.0)
    assert result.reason == "supervisor"
    assert result.exit_code == EXIT_SUPERVISOR
    assert result.stop is not None
    columns = read_run_log(result.log_path)
    samples = columns["sample"]
    # complete to the stop, numbered on from the probe's first (the approach's is 0)
    np.testing.assert_array_equal(samples, samples[0] + np.arange(len(samples)))
    # stopped within about a second of the fault (50 periods), long before the 20 s end
    assert FAULT_AT_TICK <= len(samples) < FAULT_AT_TICK + 1.5 / 0.02
    return result


@pytest.fixture
def plant() -> PlantProcess:
    process = PlantProcess()
    yield process
    if process.proc.poll() is None:
        process.proc.send_signal(signal.SIGCONT)
        process.proc.kill()
        process.proc.wait()


def _address(plant: PlantProcess) -> str:
    match = plant.wait_for(r"listening on (\S+):(\d+)")
    return f"socket://{match.group(1)}:{match.group(2)}"


def test_a_killed_socket_plant_stops_the_run_as_a_lost_link(
    plant: PlantProcess, tmp_path: Path
) -> None:
    result = _run_with_fault(_address(plant), plant.proc.kill, tmp_path)
    assert result.stop is not None
    assert result.stop.reason in ("link_lost", "link_timeout")


def test_a_stopped_socket_plant_stops_the_run_as_a_link_timeout(
    plant: PlantProcess, tmp_path: Path
) -> None:
    def stop_plant() -> None:
        os.kill(plant.proc.pid, signal.SIGSTOP)

    result = _run_with_fault(_address(plant), stop_plant, tmp_path)
    assert result.stop is not None
    assert result.stop.reason == "link_timeout"
    # what timed out, after how long, and where the limit is set
    assert "the socket driver's" in result.stop.message


can_remote = pytest.importorskip("can_remote", reason="python-can-remote is not installed")


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGSTOP], ids=["SIGKILL", "SIGSTOP"])
def test_a_killed_or_stopped_can_plant_stops_the_run(sig: int, tmp_path: Path) -> None:
    from tests.drivers.can.conftest import remote_bus

    with remote_bus(tmp_path, plant_may_die=True) as bus:

        def fault() -> None:
            os.kill(bus.plant.pid, sig)

        uri = f"can://remote/{bus.url}?client_id=21"
        result = _run_with_fault(uri, fault, tmp_path / "run")
        if sig == signal.SIGSTOP:
            os.kill(bus.plant.pid, signal.SIGCONT)
    assert result.stop is not None
    assert result.stop.reason in ("no_fresh_obs", "link_timeout")


def test_a_dead_can_server_stops_both_ends_with_one_line_each(tmp_path: Path) -> None:
    """The can_remote server behind the bus dies mid-run: the controller's supervisor
    stops the run (link_lost), and the plant stops its robot and exits 2 with one
    ``hil-bench: error:`` line, not a traceback."""
    from tests.drivers.can.conftest import remote_bus

    with remote_bus(tmp_path, plant_may_die=True) as bus:
        assert bus.server is not None
        server = bus.server
        uri = f"can://remote/{bus.url}?client_id=22"
        result = _run_with_fault(uri, server.kill, tmp_path / "run")
        plant_rc = bus.plant.wait(timeout=10)
        plant_output = list(bus.plant_output)
    assert result.stop is not None
    assert result.stop.reason == "link_lost"
    assert "went away" in result.stop.message or "send failed" in result.stop.message
    assert plant_rc == 2
    errors = [line for line in plant_output if line.startswith("hil-bench: error:")]
    assert len(errors) == 1, plant_output
    assert "the robot was stopped" in errors[0]
    assert not any("Traceback" in line for line in plant_output), plant_output
