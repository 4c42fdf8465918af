"""The supervisor: one test per rule, each with the reason, the periods until the stop,
the robot stopped afterwards, the exit code and a complete log up to the stop."""

from __future__ import annotations

import math
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest

from drivers.loopback import LoopbackDriver
from drivers.types import Command, Observation, RobotState
from hil_bench.adrc.presets import controller_preset
from hil_bench.controllers import AxisPairing
from hil_bench.controllers.adrc_law import AdrcLaw
from hil_bench.runner.controller import EyeHandController
from hil_bench.runner.supervisor import Supervisor
from hil_bench.runtime.loop import FixedPeriodLoop, RunStopped, StopReason, Tick
from hil_bench.scenarios.judging import SuperviseSpec
from hil_bench.telemetry.verdicts import EXIT_SUPERVISOR
from hil_bench.types import RobotStatus
from tests.runner.conftest import run_shipped

H_S = 0.02


def _stopped(tmp_path: Path, *overrides: str, scenario: str = "paper-static") -> tuple:
    result, columns = run_shipped(scenario, tmp_path, overrides)
    assert result.reason == "supervisor"
    assert result.exit_code == EXIT_SUPERVISOR
    assert result.stop is not None
    # a complete log up to the stop: one row per tick, numbered on from the probe's first
    # (negative: the approach starts at sample 0)
    samples = columns["sample"]
    np.testing.assert_array_equal(samples, samples[0] + np.arange(len(samples)))
    assert samples[0] in (0, -65)  # paper-static probes for 65 ticks unless given a pairing
    return result, columns


def test_a_frozen_camera_stops_the_run_after_stale_periods(tmp_path: Path) -> None:
    result, columns = _stopped(tmp_path, "faults.freeze=[{start=20, length=100}]")
    assert result.stop.reason == "no_fresh_obs"
    assert "limit supervise.stale_periods = 10" in result.stop.message
    assert columns["sample"][-1] == 29  # approach samples 20..29 stale: the 10th stops it
    assert np.isnan(columns["cmd_vx_mm_s"][-1])  # no command in the stopping tick


def test_a_target_outside_the_image_stops_the_run_as_feature_lost(tmp_path: Path) -> None:
    result, columns = _stopped(tmp_path, "plant.target.position_px=[900, 0]")
    assert result.stop.reason == "feature_lost"
    assert "supervise.feature_lost_s = 0.5 s" in result.stop.message
    # the probe needs the hand alone; the approach then misses the target for 26 periods
    assert columns["sample"][0] == -65
    assert columns["sample"][-1] == 25  # missing for 26 periods > 0.5 s


def test_a_flipped_axis_sign_stops_the_run_as_a_wrong_control_direction(tmp_path: Path) -> None:
    result, columns = _stopped(tmp_path, 'controller.pairing={x="-x", y="+y"}')
    assert result.stop.reason == "wrong_direction"
    assert result.stop.message.startswith("image x:")
    assert len(columns["sample"]) <= 60  # within about one direction window (50 periods)
    # the hand is stopped afterwards: the last rows show it, and meta.json says why
    assert result.counts["commands_sent"] == len(columns["sample"]) - 1


def test_saturated_control_for_too_long_stops_the_run(tmp_path: Path) -> None:
    result, columns = _stopped(tmp_path, "controller.u_max_mm_s=15")
    assert result.stop.reason == "saturated"
    assert "supervise.saturated_s = 2.0 s" in result.stop.message
    u = np.abs(np.column_stack([columns["u_x_mm_s"], columns["u_y_mm_s"]]))
    saturated = np.flatnonzero(np.isclose(u.max(axis=1), 15.0))
    # stopped in the 101st period (> 2.0 s) of a control at its limit
    assert len(columns["sample"]) - 1 - saturated[0] == 100


def test_an_unreachable_target_stops_the_run_with_the_plant_at_its_limit(tmp_path: Path) -> None:
    # the plant brakes the hand to a stop at the shoulder's end stop and reports
    # LIMIT_ACTIVE while it holds it there
    result, _ = _stopped(tmp_path, "plant.target.position_px=[-280, -250]")
    assert result.stop.reason == "saturated"
    assert "the plant limiting it" in result.stop.message
    assert "supervise.saturated_s" in result.stop.message


def test_the_plant_watchdog_stopping_the_robot_stops_the_run(tmp_path: Path) -> None:
    # nothing gets through for 5 periods from sample 20: the plant's 48 ms watchdog trips
    result, columns = _stopped(tmp_path, "faults.burst=[{start=20, length=5}]")
    assert result.stop.reason == "watchdog_stop"
    # the last command reached the robot at tick 19 (t = 0.38 s); 60 ms later, at the
    # advance of tick 22, the watchdog stops it; the read of tick 23 shows it
    assert columns["sample"][-1] == 23
    assert "watchdog" in result.stop.message


def test_a_plant_that_goes_silent_stops_the_run_as_a_link_timeout(tmp_path: Path) -> None:
    import threading

    from tests.drivers.socket.conftest import running_server

    with running_server() as server:
        host, port = server.address
        release = threading.Event()

        def stall() -> None:  # the plant server stops answering for 2 s
            with server.core.lock:
                release.wait(2.0)

        stalled = threading.Timer(0.3, stall)
        stalled.start()
        try:
            result, columns = run_shipped(
                "paper-static",
                tmp_path,
                (f'run.driver="socket://{host}:{port}?timeout_s=0.2"', "run.duration_s=60"),
            )
        finally:
            release.set()
            stalled.join()
    assert result.reason == "supervisor"
    assert result.exit_code == EXIT_SUPERVISOR
    assert result.stop is not None
    assert result.stop.reason == "link_timeout"
    assert "0.2 s" in result.stop.message  # what timed out, after how long
    samples = columns["sample"]
    assert 0 < len(samples) < 3000
    np.testing.assert_array_equal(samples, samples[0] + np.arange(len(samples)))


# -- rules that need a fault no wrapper injects: the supervisor on its own ------------------


class _ScriptedController(EyeHandController):
    """An EyeHandController whose velocity is scripted (u = the first two components)."""

    def __init__(self, velocities: list[tuple[float, float, float]]) -> None:
        super().__init__(AdrcLaw(controller_preset("table1"), H_S), H_S, AxisPairing())
        self._velocities = iter(velocities)

    def control(self, obs: Observation, tick: Tick) -> tuple[float, float, float]:
        velocity = next(self._velocities)
        self.held = False
        return velocity


def _obs(k: int, hand: tuple[float, float], status: RobotStatus) -> Observation:
    state = RobotState((0.0, 0.0, 0.0), (), status, k - 1, k * H_S)
    return Observation(k, k * H_S, hand, (100.0, 0.0), robot_state=state)


def _tick(k: int) -> Tick:
    return Tick(k, k, k * H_S, H_S, H_S)


def _drive(supervisor: Supervisor, hands: list, status: RobotStatus) -> int:
    """Feed the supervisor observations; return the tick it stopped in."""
    for k, hand in enumerate(hands):
        obs = _obs(k, hand, status)
        supervisor.stop(obs, _tick(k))
        supervisor.control(obs, _tick(k))
    raise AssertionError("the supervisor never stopped")


ENABLED = RobotStatus.POWERED | RobotStatus.ENABLED


def test_an_error_growing_more_than_the_target_moves_stops_the_run_as_diverging() -> None:
    # the hand drifts along y, 2 px per period, while the control (along x only, and
    # obeyed) cannot explain it: the error grows; the target does not move
    hands = [(10.0 + 0.2 * k, 2.0 * k) for k in range(200)]
    supervisor = Supervisor(SuperviseSpec(), _ScriptedController([(1.0, 0.0, 0.0)] * 200), H_S)
    with pytest.raises(RunStopped) as stop:
        _drive(supervisor, hands, ENABLED)
    assert stop.value.reason == "diverging"
    assert "supervise.direction_px = 30.0 px" in stop.value.message


def test_a_non_finite_control_is_never_sent_and_stops_the_run() -> None:
    controller = _ScriptedController([(1.0, 0.0, 0.0), (math.nan, 0.0, 0.0)])
    driver = LoopbackDriver()
    sent: list[Command] = []
    with driver:
        supervisor = Supervisor(SuperviseSpec(), controller, H_S)
        loop = FixedPeriodLoop(
            driver,
            supervisor.control,
            period_s=H_S,
            stop=supervisor.stop,
            on_tick=lambda o: sent.append(o.command) if o.command else None,
            max_ticks=10,
        )
        result = loop.run()
    assert result.reason is StopReason.SUPERVISOR
    assert result.stopped is not None
    assert result.stopped.reason == "non_finite_control"
    assert result.ticks == 2  # stopped in the tick that computed it
    assert len(sent) == 1
    assert all(math.isfinite(v) for v in sent[0].velocity_mm_s)


def test_a_robot_reporting_itself_disabled_twice_stops_the_run() -> None:
    supervisor = Supervisor(SuperviseSpec(), _ScriptedController([(0.0, 0.0, 0.0)] * 10), H_S)
    supervisor.stop(_obs(0, (0.0, 0.0), ENABLED), _tick(0))
    supervisor.stop(_obs(1, (0.0, 0.0), RobotStatus.POWERED), _tick(1))  # once: a race
    with pytest.raises(RunStopped) as stop:
        supervisor.stop(_obs(2, (0.0, 0.0), RobotStatus.POWERED), _tick(2))
    assert stop.value.reason == "robot_disabled"


def test_a_robot_fault_stops_the_run_at_once() -> None:
    supervisor = Supervisor(SuperviseSpec(), _ScriptedController([]), H_S)
    with pytest.raises(RunStopped) as stop:
        supervisor.stop(_obs(0, (0.0, 0.0), ENABLED | RobotStatus.FAULT), _tick(0))
    assert stop.value.reason == "robot_fault"


def _feed(supervisor: Supervisor, observations: list[Observation], start: int) -> None:
    for k, obs in enumerate(observations, start):
        supervisor.stop(obs, _tick(k))


def test_a_plant_clock_falling_behind_stops_a_real_time_run() -> None:
    supervisor = Supervisor(
        SuperviseSpec(plant_lag_s=0.1), _ScriptedController([]), H_S, realtime=True
    )
    for k in range(10):  # the plant keeps up
        supervisor.stop(_obs(k, (0.0, 0.0), ENABLED), _tick(k))
    late = [  # the loop goes on; the plant's stamp moves at a tenth of its pace
        Observation(
            k,
            0.18 + (k - 9) * H_S / 10,
            (0.0, 0.0),
            (100.0, 0.0),
            robot_state=_obs(k, (0.0, 0.0), ENABLED).robot_state,
        )
        for k in range(10, 40)
    ]
    with pytest.raises(RunStopped) as stop:
        _feed(supervisor, late, start=10)
    assert stop.value.reason == "plant_lag"
    assert "supervise.plant_lag_s = 0.1 s" in stop.value.message


def test_a_switched_off_supervisor_never_stops() -> None:
    supervisor = Supervisor(SuperviseSpec(enabled=False), _ScriptedController([]), H_S)
    for k in range(50):
        supervisor.stop(_obs(0, (0.0, 0.0), RobotStatus.FAULT), _tick(k))  # stale and faulted


def test_the_shipped_scenarios_are_not_stopped(tmp_path: Path) -> None:
    for name in ("paper-static", "paper-circle", "paper-experiment"):
        result, _ = run_shipped(name, tmp_path / name)
        assert result.stop is None, result.stop


class RecordingLoopback(LoopbackDriver):
    """The loopback double, keeping what it was told after the run ended."""

    log: ClassVar[list[str]] = []

    def _write(self, cmd: Command) -> None:
        RecordingLoopback.log.append(f"write {cmd.velocity_mm_s}")
        super()._write(cmd)

    def _deactivate(self) -> None:
        RecordingLoopback.log.append("deactivate")
        super()._deactivate()

    def _close(self) -> None:
        RecordingLoopback.log.append("close")
        super()._close()


def test_a_stop_commands_zero_velocity_then_disables_and_closes(tmp_path: Path) -> None:
    from drivers.registry import DriverEntry, default_registry
    from hil_bench.runner import run_scenario
    from hil_bench.scenarios import load_scenario

    registry = default_registry().with_entry(
        DriverEntry("recording", f"{__name__}:RecordingLoopback")
    )
    scenario, _ = load_scenario(
        "paper-static", ['run.driver="recording"', 'controller.pairing={x="-x", y="+y"}']
    )
    RecordingLoopback.log.clear()
    result = run_scenario(scenario, tmp_path, figures=False, registry=registry)
    assert result.stop is not None
    assert result.stop.reason == "wrong_direction"
    assert RecordingLoopback.log[-3:] == ["write (0.0, 0.0, 0.0)", "deactivate", "close"]


def test_the_threshold_stop_waits_for_the_approach(tmp_path: Path) -> None:
    # the target a few px from the hand: the probe's moves pass through the threshold,
    # but only the approach may end the run there
    result, columns = run_shipped(
        "paper-experiment", tmp_path, ("plant.target.positions_px=[[22, 4], [22, 4]]",)
    )
    assert result.reason == "stop_condition"
    assert columns["sample"][0] < 0
    assert columns["sample"][-1] >= 0
