"""CanDriver against the plant node on an in-process virtual bus (node in a thread)."""

from __future__ import annotations

import math
from pathlib import Path

import can
import numpy as np
import pytest

from drivers.can import CanDriver
from drivers.can.codec import frame_id
from drivers.can.messages import Hello, StateStatus, Step, VelocityCommand
from drivers.contract import ContractOptions, check_driver
from drivers.types import Command
from hil_bench.errors import BusyError, ConfigError
from hil_bench.runner import run_scenario
from hil_bench.scenarios import load_scenario
from hil_bench.telemetry import read_run_log
from hil_bench.types import RobotStatus
from tests.helpers import driver_for

from .conftest import VirtualNode, virtual_node


def test_can_driver_meets_the_contract_in_lockstep(node: VirtualNode) -> None:
    check_driver(lambda: CanDriver("virtual", node.channel, client_id=3))


def test_can_driver_meets_the_contract_in_real_time() -> None:
    with virtual_node(servo_period_s=0.016) as n:
        check_driver(
            lambda: CanDriver(
                "virtual", n.channel, client_id=3, time_mode="realtime", fresh_wait_s=0.1
            ),
            ContractOptions(reads_to_apply=5),
        )


def test_a_uri_with_options_makes_a_driver_from_the_scenario() -> None:
    scenario, _ = load_scenario(
        "paper-static", ["run.time_mode=realtime", "controller.period_s=0.01"]
    )
    d = driver_for(
        "can://remote/ws://127.0.0.1:1?bitrate=500000&client_id=9&timeout_s=0.5",
        scenario=scenario,
        base_dir=Path("."),
    )
    assert isinstance(d, CanDriver)
    assert (d.interface, d.channel, d.bitrate, d.client_id) == (
        "remote",
        "ws://127.0.0.1:1",
        500000,
        9,
    )
    assert not d.lockstep
    assert d.period_s == 0.01
    assert d.timeout_s == 0.5
    with pytest.raises(ConfigError, match="unknown option"):
        driver_for("can://virtual/x?colour=red")
    with pytest.raises(ConfigError, match="client_id"):
        driver_for("can://virtual/x?client_id=0")


def test_a_second_controller_is_refused_while_one_holds_the_robot(node: VirtualNode) -> None:
    with CanDriver("virtual", node.channel, client_id=1) as first:
        second = CanDriver("virtual", node.channel, client_id=2, timeout_s=1.0)
        with pytest.raises(BusyError, match="held by another controller"):
            second.configure()
        second.close()
        first.write(Command(0, (5.0, 0.0, 0.0), 0.0))
        first.advance(0.02)
        state = first.read().robot_state
        assert state is not None
        assert state.last_applied_seq == 0
        assert state.status & RobotStatus.ENABLED
    assert node.core.refused_sessions == 1


def test_the_latency_of_each_command_is_measured_and_exposed(node: VirtualNode) -> None:
    with CanDriver("virtual", node.channel, client_id=4) as d:
        d.read()
        assert d.last_latency_s is None
        for seq in range(3):
            d.write(Command(seq, (1.0, 0.0, 0.0), 0.0))
            d.advance(0.02)
            d.read()
            assert d.last_latency_s is not None
            assert 0.0 < d.last_latency_s < 1.0
        d.advance(0.02)
        d.read()
        assert d.last_latency_s is None  # nothing newly applied in this sample
        assert len(d.latencies_s) == 3
        assert d.counter_errors.errors == 0


def _samples_to_threshold(error_px: np.ndarray, threshold_px: float) -> int:
    below = np.flatnonzero(error_px < threshold_px)
    return int(below[0]) if below.size else -1


def test_paper_static_in_lockstep_over_can_matches_sim(tmp_path: Path) -> None:
    scenario, _ = load_scenario("paper-static", ["run.duration_s=6"])
    sim = run_scenario(scenario, tmp_path / "sim", figures=False)
    with virtual_node(("run.duration_s=6",)) as n:
        over_can = scenario.model_copy(
            update={
                "run": scenario.run.model_copy(
                    update={"driver": f"can://virtual/{n.channel}?client_id=7"}
                )
            }
        )
        result = run_scenario(over_can, tmp_path / "can", figures=False)
    a, b = read_run_log(sim.log_path), read_run_log(result.log_path)
    err_sim = np.asarray(a["error_px"], dtype=float)  # measured error: CAN carries no truth
    err_can = np.asarray(b["error_px"], dtype=float)
    threshold = scenario.run.threshold_px
    n_sim, n_can = (
        _samples_to_threshold(err_sim, threshold),
        _samples_to_threshold(err_can, threshold),
    )
    assert n_sim > 0
    assert abs(n_sim - n_can) <= 1
    assert len(err_sim) == len(err_can)
    assert abs(err_sim[-1] - err_can[-1]) <= 0.5
    latency = np.asarray(b["latency_s"], dtype=float)
    assert np.count_nonzero(np.isfinite(latency)) > len(latency) // 2


@pytest.mark.parametrize("suffix", [".blf", ".asc"])
def test_the_bus_traffic_of_a_run_is_recorded_and_reads_back(tmp_path: Path, suffix: str) -> None:
    log = tmp_path / f"node{suffix}"
    with virtual_node(log_path=log) as n, CanDriver("virtual", n.channel, client_id=5) as d:
        for seq in range(4):
            d.write(Command(seq, (2.0, 0.0, 0.0), 0.0))
            d.advance(0.02)
            d.read()
    frames = list(can.LogReader(str(log)))
    ids = [f.arbitration_id for f in frames]
    for kind in (Hello, VelocityCommand, Step, StateStatus):
        assert frame_id(kind) in ids, kind.__name__
    assert ids.count(frame_id(VelocityCommand)) == 4
    assert all(math.isfinite(f.timestamp) for f in frames)
    stamps = [f.timestamp for f in frames]
    assert stamps[-1] - stamps[0] < 30.0


def test_a_first_command_number_past_the_seq_modulus_is_refused(node: VirtualNode) -> None:
    with (
        CanDriver("virtual", node.channel, client_id=8) as d,
        pytest.raises(ConfigError, match="first command number must be below 1024"),
    ):
        d.write(Command(5000, (1.0, 0.0, 0.0), 0.0))
