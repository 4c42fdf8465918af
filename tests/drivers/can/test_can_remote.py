"""Across processes: a can_remote server and ``hil-bench plant --transport can`` as subprocesses.

The tests of this module share one server and one plant node (module fixture)
and run in file order: the killed-controller test leaves the robot held by a
dead client, and the last test stops the node and reads its log back.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
import time
from pathlib import Path

import can
import numpy as np
import pytest

from drivers.can.bus import CanLink, open_bus
from drivers.can.codec import decode, frame_id
from drivers.can.messages import NodeStatus, StateStatus, StopReason, VelocityCommand
from hil_bench.runner import run_scenario
from hil_bench.scenarios import load_scenario
from hil_bench.telemetry import read_run_log

from .conftest import TIMEOUT_S, RemoteBus, terminate

pytest.importorskip("can_remote", reason="python-can-remote is not installed")

SCENARIO, _ = load_scenario("paper-static", ["run.duration_s=6"])


def _with_driver(uri: str, *overrides: str):  # type: ignore[no-untyped-def]
    scenario, _ = load_scenario("paper-static", ["run.duration_s=6", *overrides])
    return scenario.model_copy(update={"run": scenario.run.model_copy(update={"driver": uri})})


def _first_below(error_px: np.ndarray, threshold_px: float) -> int:
    below = np.flatnonzero(error_px < threshold_px)
    return int(below[0]) if below.size else -1


def test_paper_static_in_lockstep_across_processes_matches_sim(
    remote: RemoteBus, tmp_path: Path
) -> None:
    sim = run_scenario(SCENARIO, tmp_path / "sim", figures=False)
    over_can = run_scenario(
        _with_driver(f"can://remote/{remote.url}?client_id=11"), tmp_path / "can", figures=False
    )
    a, b = read_run_log(sim.log_path), read_run_log(over_can.log_path)
    err_sim, err_can = (np.asarray(c["error_px"], dtype=float) for c in (a, b))
    threshold = SCENARIO.run.threshold_px
    assert abs(_first_below(err_sim, threshold) - _first_below(err_can, threshold)) <= 1
    assert abs(err_sim[-1] - err_can[-1]) <= 0.5


def test_a_real_time_run_across_processes_reaches_the_threshold_with_latency(
    remote: RemoteBus, tmp_path: Path
) -> None:
    scenario = _with_driver(
        f"can://remote/{remote.url}?client_id=12",
        "run.time_mode=realtime",
        "run.stop_on_threshold=true",
        "run.duration_s=10",
    )
    result = run_scenario(scenario, tmp_path / "rt", figures=False)
    assert result.reason == "stop_condition", (result.stop, result.summary)
    latency_s = np.asarray(read_run_log(result.log_path)["latency_s"], dtype=float)
    measured = latency_s[np.isfinite(latency_s)]
    assert measured.size > len(latency_s) // 2  # most samples show a newly applied command
    assert 0.0 < np.median(measured) < 0.05  # at most a servo cycle (16 ms) plus the hops


_KILLED = textwrap.dedent("""
    import os, sys
    from drivers.can import CanDriver
    from drivers.types import Command
    d = CanDriver("remote", sys.argv[1], client_id=13, time_mode="realtime", fresh_wait_s=0.1)
    d.configure(); d.activate()
    for seq in range(25):
        d.read(); d.write(Command(seq, (40.0, 0.0, 0.0), 0.0)); d.advance(0.02)
    print("moving", flush=True)
    os._exit(0)  # killed: no DISABLE, no BYE, the heartbeat just stops
""")


def test_a_killed_controller_leaves_the_robot_stopped_within_the_watchdog_time(
    remote: RemoteBus,
) -> None:
    listener = CanLink(open_bus("remote", remote.url))
    listener.start_receiver()
    try:
        out = subprocess.run(
            [sys.executable, "-c", _KILLED, remote.url],
            capture_output=True,
            text=True,
            timeout=60,
            cwd=Path(__file__).resolve().parents[3],
        )
        assert "moving" in out.stdout, out.stderr
        last_command_s = stopped_s = heartbeat_lost_s = None
        reason = None
        deadline = time.perf_counter() + TIMEOUT_S
        while heartbeat_lost_s is None and time.perf_counter() < deadline:
            item = listener.get(0.1)
            if item is None:
                continue
            arrival_s, frame = item
            if frame.arbitration_id == frame_id(VelocityCommand):
                last_command_s = arrival_s
            elif frame.arbitration_id == frame_id(StateStatus) and last_command_s is not None:
                status = decode(frame)
                assert isinstance(status, StateStatus)
                if stopped_s is None and not status.enabled:
                    stopped_s, reason = arrival_s, status.stop_reason
            elif frame.arbitration_id == frame_id(NodeStatus) and stopped_s is not None:
                node = decode(frame)
                if isinstance(node, NodeStatus) and node.heartbeat_lost:
                    heartbeat_lost_s = arrival_s
    finally:
        listener.close()
    assert last_command_s is not None
    assert stopped_s is not None
    assert heartbeat_lost_s is not None
    servo_s = 0.016
    assert stopped_s - last_command_s <= 3 * servo_s + 3 * servo_s  # watchdog + slack
    assert reason is StopReason.WATCHDOG
    assert heartbeat_lost_s - last_command_s <= 0.1 + 0.25  # ConsumerTimeoutMs + status cycle


def test_the_plant_node_log_reads_back_and_replays(remote: RemoteBus, tmp_path: Path) -> None:
    assert terminate(remote.plant) == 0
    frames = list(can.LogReader(str(remote.plant_log)))
    ids = {f.arbitration_id for f in frames}
    assert {frame_id(VelocityCommand), frame_id(StateStatus), frame_id(NodeStatus)} <= ids
    player = subprocess.run(
        [
            sys.executable,
            "-m",
            "can.player",
            "-i",
            "virtual",
            "-c",
            "replay",
            "--ignore-timestamps",
            "-v",
            str(remote.plant_log),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert player.returncode == 0, player.stderr
    assert player.stdout.count("ID:") >= min(len(frames), 100)
