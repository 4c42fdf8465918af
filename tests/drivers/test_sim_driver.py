"""The sim driver: the driver contract, lockstep determinism, real-time catch-up."""

import math

import pytest

from drivers.contract import CHECKS, ContractOptions
from drivers.sim import SimDriver, plant_config_from_scenario
from drivers.types import Command
from hil_bench.errors import ConfigError
from hil_bench.scenarios import load_scenario

SCENARIO, _ = load_scenario("paper-static")


def _make() -> SimDriver:
    return SimDriver(scenario=SCENARIO)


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
    observations = _drive(SimDriver(scenario=SCENARIO), (50.0, 0.0, 0.0), 26)
    start, end = observations[1].truth.hand_px_true, observations[-1].truth.hand_px_true
    moved_s = 0.02 * 24  # from the read at t = 0.02 s to the one at t = 0.5 s
    assert (end[0] - start[0]) / moved_s == pytest.approx(0.713 * 50.0, rel=0.02)
    assert abs(end[1] - start[1]) < 0.5


def test_an_observation_reports_the_last_applied_command() -> None:
    observations = _drive(_make(), (10.0, 0.0, 0.0), 3)
    assert observations[0].robot_state.last_applied_seq == -1
    assert observations[2].robot_state.last_applied_seq == 1
    assert observations[2].robot_state.last_applied_stamp_s == pytest.approx(0.02)


class _FakeWallClock:
    def __init__(self) -> None:
        self.now_s = 100.0

    def __call__(self) -> float:
        return self.now_s


def test_real_time_mode_advances_the_plant_with_the_wall_clock() -> None:
    clock = _FakeWallClock()
    driver = SimDriver(scenario=SCENARIO, time_mode="realtime", clock=clock)
    with driver:
        assert not driver.lockstep
        first = driver.read()
        driver.write(Command(0, (40.0, 0.0, 0.0), 0.0))
        driver.advance(0.02)  # a no-op in real time
        assert driver.read().stamp_s == first.stamp_s
        clock.now_s += 0.5  # half a second of wall time
        later = driver.read()
    assert later.stamp_s == pytest.approx(0.5, abs=1.0 / 240.0)
    moved_px = later.truth.hand_px_true[0] - first.truth.hand_px_true[0]
    assert moved_px == pytest.approx(0.713 * 40.0 * 0.5, rel=0.03)


def test_a_missing_marker_gives_no_positions_instead_of_a_crash() -> None:
    scenario, _ = load_scenario("paper-static", ["plant.target.position_px=[900, 0]"])
    with SimDriver(scenario=scenario) as driver:
        obs = driver.read()
    assert obs.hand_px is None
    assert obs.target_px is None
    assert obs.truth is not None
    assert math.isfinite(obs.truth.hand_px_true[0])


def test_the_plant_config_follows_the_scenario() -> None:
    config = plant_config_from_scenario(SCENARIO)
    assert config.camera_preset == "workcell"
    assert config.noise_clip_px == 5.0
    assert config.seed == SCENARIO.run.seed
    assert config.dynamics == "kinematic"
    physics, _ = load_scenario("paper-static", ["plant.dynamics=physics"])
    assert plant_config_from_scenario(physics).dynamics == "physics"


def test_an_unknown_time_mode_is_refused() -> None:
    with pytest.raises(ConfigError, match="time_mode"):
        SimDriver(scenario=SCENARIO, time_mode="fast")


def test_the_gui_without_a_display_is_refused_with_a_clear_error(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    driver = SimDriver(scenario=SCENARIO, gui=True)
    with pytest.raises(ConfigError, match="needs a display"):
        driver.configure()
    driver.close()


def test_the_truth_carries_the_true_target_that_rendering_only_estimates() -> None:
    scenario, _ = load_scenario("paper-static", ["run.mode=rendered"])
    with SimDriver(scenario=scenario) as driver:
        obs = driver.read()
        assert obs.truth is not None
        assert obs.truth.target_px_true is not None
        assert obs.truth.target_px_true == pytest.approx((200.0, -100.0), abs=1e-9)
        assert obs.target_px is not None
        assert math.dist(obs.target_px, obs.truth.target_px_true) < 0.5  # detected, not exact
