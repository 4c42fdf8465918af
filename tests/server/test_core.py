"""The plant service's core: one holder at a time, a fresh plant per session, its settings."""

from __future__ import annotations

import pytest

from hil_bench.errors import BusyError, ConfigError, LifecycleError
from hil_bench.plant import PlantConfig
from hil_bench.server import PlantServerCore, ServiceConfig, SessionOptions
from hil_bench.vision.camera import CameraModel

LOCKSTEP = SessionOptions(lockstep=True, period_s=0.02)


def _core(**service: float) -> PlantServerCore:
    return PlantServerCore(
        PlantConfig(camera=CameraModel.from_preset("workcell")),
        ServiceConfig(**service),
        hand_start_px=(10.0, -5.0),
    )


def test_a_session_starts_with_the_hand_at_its_start_pixel_on_a_fresh_plant() -> None:
    core = _core()
    first = core.open_session("a", LOCKSTEP)
    first.enable()
    first.set_velocity(0, (50.0, 0.0, 0.0))
    for _ in range(5):
        first.advance(0.02)
    assert first.sample().hand_px_true != pytest.approx((10.0, -5.0), abs=0.5)
    core.close_session("a")
    again = core.open_session("b", LOCKSTEP)
    assert again.plant is not first.plant
    assert again.sample().hand_px_true == pytest.approx((10.0, -5.0), abs=0.01)  # IK: 0.01 mm
    core.close()


def test_only_the_holder_gets_the_session_and_a_second_controller_is_busy() -> None:
    core = _core()
    core.open_session("a", LOCKSTEP)
    with pytest.raises(BusyError, match="held by another controller"):
        core.open_session("b", LOCKSTEP)
    assert core.refused_sessions == 1
    with pytest.raises(LifecycleError, match="holds no session"):
        core.session("b")
    core.close_session("b")  # not the holder: ignored
    assert core.holder == "a"
    core.close()
    assert core.holder is None


def test_the_physics_step_divides_the_session_period() -> None:
    core = _core()
    session = core.open_session("a", SessionOptions(lockstep=True, period_s=0.01))
    assert session.plant.config.physics_step_s == pytest.approx(0.01 / 3)
    core.close()
    realtime = core.open_session("a", SessionOptions(lockstep=False))
    assert realtime.plant.config.physics_step_s == pytest.approx(0.016 / 4)
    assert core.realtime_session is realtime
    core.close()


def test_the_service_settings_reach_the_session() -> None:
    core = _core(servo_period_s=0.01, watchdog_s=0.2, max_accel_mm_s2=500.0)
    session = core.open_session("a", LOCKSTEP)
    assert (session.servo_period_s, session.watchdog_s, session.max_accel_mm_s2) == (
        0.01,
        0.2,
        500.0,
    )
    core.close()


@pytest.mark.parametrize(
    "service", [{"servo_period_s": 0.0}, {"watchdog_s": -1.0}, {"max_accel_mm_s2": float("nan")}]
)
def test_bad_service_settings_are_refused(service: dict[str, float]) -> None:
    with pytest.raises(ConfigError):
        ServiceConfig(**service)


def test_a_lockstep_session_needs_a_period() -> None:
    with pytest.raises(ConfigError, match="period_s"):
        _core().open_session("a", SessionOptions(lockstep=True))
