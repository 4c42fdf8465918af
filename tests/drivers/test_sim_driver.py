"""The sim driver: the driver contract, lockstep determinism, real-time catch-up, and the
plant service's rules (watchdog, limits) that it shares with the socket and CAN plants."""

import dataclasses
import math
from typing import Any

import pytest

from drivers.contract import CHECKS, ContractOptions
from drivers.lifecycle import DriverState
from drivers.sim import SimDriver
from drivers.types import Command
from drivers.uri import UriForm, parse_uri
from hil_bench.errors import ConfigError, LifecycleError
from hil_bench.runner.drivers import driver_context
from hil_bench.scenarios import load_scenario
from hil_bench.scenarios.plant import plant_config_from_scenario
from hil_bench.scenarios.schema import Scenario
from hil_bench.types import RobotStatus
from hil_bench.vision.camera import CameraModel
from tests.helpers import FakeClock

SCENARIO, _ = load_scenario("paper-static")


def _sim(
    scenario: Scenario = SCENARIO, uri: str = "sim", time_mode: str | None = None, **options: Any
) -> SimDriver:
    context = driver_context(scenario, options=options)
    if time_mode is not None:
        context = dataclasses.replace(context, time_mode=time_mode)  # type: ignore[arg-type]
    return SimDriver.from_spec(parse_uri(uri, UriForm.NAME), context)


def _make() -> SimDriver:
    return _sim()


@pytest.mark.parametrize("check", CHECKS, ids=lambda c: c.__name__)
def test_sim_driver_meets_the_driver_contract(check) -> None:  # type: ignore[no-untyped-def]
    check(_make, ContractOptions(period_s=0.02, velocity_mm_s=(20.0, -20.0, 0.0)))


def _drive(driver: SimDriver, velocity_mm_s: tuple[float, float, float], ticks: int) -> list:
    observations = []
    with driver:
        for k in range(ticks):
            observations.append(driver.read())
            driver.write(Command(k, velocity_mm_s, k * 0.02))
            driver.advance(0.02)
    return observations


def test_lockstep_runs_are_identical_for_a_seed() -> None:
    first = _drive(_make(), (30.0, 10.0, 0.0), 20)
    second = _drive(_make(), (30.0, 10.0, 0.0), 20)
    assert [o.hand_px for o in first] == [o.hand_px for o in second]
    assert [o.stamp_s for o in first] == pytest.approx([k * 0.02 for k in range(20)])


def test_a_command_moves_the_hand_image_the_paired_way() -> None:
    # workcell camera, default pairing image x -> +x, image y -> +y: J = diag(0.713, 0.830)
    observations = _drive(_sim(), (50.0, 0.0, 0.0), 26)
    start, end = observations[1].truth.hand_px_true, observations[-1].truth.hand_px_true
    moved_s = 0.02 * 24  # from the read at t = 0.02 s to the one at t = 0.5 s
    assert (end[0] - start[0]) / moved_s == pytest.approx(0.713 * 50.0, rel=0.02)
    assert abs(end[1] - start[1]) < 0.5


def test_an_observation_reports_the_last_applied_command() -> None:
    observations = _drive(_make(), (10.0, 0.0, 0.0), 3)
    assert observations[0].robot_state.last_applied_seq == -1
    assert observations[2].robot_state.last_applied_seq == 1
    assert observations[2].robot_state.last_applied_stamp_s == pytest.approx(0.02)


def test_real_time_mode_advances_the_plant_with_the_wall_clock() -> None:
    clock = FakeClock(100.0)
    driver = _sim(time_mode="realtime", clock=clock)
    with driver:
        assert not driver.lockstep
        first = driver.read()
        driver.write(Command(0, (40.0, 0.0, 0.0), 0.0))
        driver.advance(0.02)  # a no-op in real time
        assert driver.read().stamp_s == first.stamp_s  # no wall time has passed
        for k in range(1, 26):  # half a second of wall time, a command every 20 ms
            clock.now_s += 0.02
            driver.write(Command(k, (40.0, 0.0, 0.0), k * 0.02))
        later = driver.read()
    # plant time: the 31 whole 16 ms servo cycles completed in 0.5 s
    assert later.stamp_s == pytest.approx(31 * 0.016)
    moved_px = later.truth.hand_px_true[0] - first.truth.hand_px_true[0]
    assert moved_px == pytest.approx(0.713 * 40.0 * 31 * 0.016, rel=0.03)


def test_in_real_time_a_command_moves_the_hand_from_the_next_servo_cycle_on() -> None:
    clock = FakeClock(100.0)
    driver = _sim(time_mode="realtime", clock=clock)
    with driver:
        driver.read()
        clock.now_s += 0.010  # within the first 16 ms cycle
        driver.write(Command(0, (40.0, 0.0, 0.0), 0.0))
        clock.now_s += 0.030  # two cycles have started since: 16 and 32 ms
        state = driver.read().robot_state
    assert state.last_applied_seq == 0
    assert state.last_applied_stamp_s == pytest.approx(0.016)  # not 0.010: causal


def test_a_missing_marker_gives_no_position_for_it_instead_of_a_crash() -> None:
    scenario, _ = load_scenario("paper-static", ["plant.target.position_px=[900, 0]"])
    with _sim(scenario) as driver:
        obs = driver.read()
    assert obs.hand_px is not None  # the hand is still seen: each feature on its own
    assert obs.target_px is None
    assert obs.truth is not None
    assert math.isfinite(obs.truth.hand_px_true[0])


def test_the_plant_config_follows_the_scenario() -> None:
    config = plant_config_from_scenario(SCENARIO)
    assert config.camera == CameraModel.from_preset("workcell")
    assert config.noise_clip_px == 5.0
    assert config.seed == SCENARIO.run.seed
    assert config.dynamics == "kinematic"
    physics, _ = load_scenario("paper-static", ["plant.dynamics=physics"])
    assert plant_config_from_scenario(physics).dynamics == "physics"


def test_an_unknown_time_mode_is_refused() -> None:
    with pytest.raises(ConfigError, match="time_mode"):
        _sim(uri="sim?time_mode=fast")
    with pytest.raises(ConfigError, match="unknown option"):
        _sim(colour="red")


def test_the_gui_without_a_display_is_refused_with_a_clear_error(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    driver = _sim(gui=True)
    with pytest.raises(ConfigError, match="needs a display"):
        driver.configure()
    driver.close()


def test_the_truth_carries_the_true_target_that_rendering_only_estimates() -> None:
    scenario, _ = load_scenario("paper-static", ["run.mode=rendered"])
    with _sim(scenario) as driver:
        obs = driver.read()
        assert obs.truth is not None
        assert obs.truth.target_px_true is not None
        assert obs.truth.target_px_true == pytest.approx((200.0, -100.0), abs=1e-9)
        assert obs.target_px is not None
        assert math.dist(obs.target_px, obs.truth.target_px_true) < 0.5  # detected, not exact


def test_the_watchdog_stops_the_robot_when_no_command_comes_in_lockstep_plant_time() -> None:
    # default watchdog: three 16 ms servo cycles = 48 ms of plant time
    driver = _sim()
    with driver:
        driver.read()
        driver.write(Command(0, (100.0, 0.0, 0.0), 0.0))
        for _ in range(3):  # 0, 20, 40 ms after the command: within 48 ms
            driver.advance(0.02)
            assert driver.read().robot_state.status & RobotStatus.ENABLED
        driver.advance(0.02)  # 60 ms without a command: the watchdog trips
        state = driver.read().robot_state
        assert not state.status & RobotStatus.ENABLED
        assert state.status & RobotStatus.WATCHDOG_STOP
        assert "watchdog" in driver.session.stop_reason
        with pytest.raises(LifecycleError, match="not enabled"):
            driver.write(Command(1, (100.0, 0.0, 0.0), 0.1))
        assert driver.state is DriverState.ERROR  # the plant refused: the driver says so
        driver.deactivate()  # leaves ERROR; the plant keeps ramping down
        for _ in range(10):  # ramped to a stop at the acceleration limit, power kept on
            driver.advance(0.02)
        assert driver.read().truth.applied_velocity_mm_s == pytest.approx((0.0, 0.0, 0.0))
        driver.activate()  # the explicit re-enable: commands are accepted again
        driver.write(Command(2, (10.0, 0.0, 0.0), 0.4))
        driver.advance(0.02)
        state = driver.read().robot_state
        assert state.status & RobotStatus.ENABLED
        assert state.last_applied_seq == 2


def test_the_watchdog_time_comes_from_the_scenario() -> None:
    scenario, _ = load_scenario("paper-static", ["plant.watchdog_ms=200"])
    driver = _sim(scenario)
    with driver:
        driver.write(Command(0, (10.0, 0.0, 0.0), 0.0))
        for _ in range(11):  # 200 ms without a command: not yet over the limit
            driver.advance(0.02)
        assert driver.read().robot_state.status & RobotStatus.ENABLED
        driver.advance(0.02)
        assert driver.read().robot_state.status & RobotStatus.WATCHDOG_STOP


def test_the_acceleration_limit_holds_on_the_sim_plant() -> None:
    # 10 000 mm/s^2: a step to 700 mm/s reaches at most 200 mm/s after one 20 ms period
    driver = _sim()
    with driver:
        driver.write(Command(0, (700.0, 0.0, 0.0), 0.0))
        driver.advance(0.02)
        applied = driver.read().truth.applied_velocity_mm_s
    assert applied[0] == pytest.approx(200.0, rel=0.02)
