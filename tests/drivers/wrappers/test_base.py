"""DriverWrapper: forwarding, unwrapped, names, the lifecycle, counts; every wrapper is a driver."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from drivers.base import Driver
from drivers.contract import check_driver
from drivers.lifecycle import DriverState
from drivers.loopback import LoopbackDriver
from drivers.types import Command
from drivers.wrappers import (
    Burst,
    CameraDelay,
    CommandDelay,
    DriverWrapper,
    Drop,
    Duplicate,
    Freeze,
    Reorder,
)
from tests.drivers.wrappers.conftest import PERIOD_S, run_ticks


class _CameraLoopback(LoopbackDriver):
    """A loopback that names its camera mode and measures a latency, as a socket driver does."""

    camera_mode = "frame stream"
    last_latency_s: float | None = 0.004


def _stack(inner: Driver) -> Driver:
    return Burst(
        Freeze(CameraDelay(Drop(inner), period_s=PERIOD_S), windows_s=(), period_s=PERIOD_S),
        windows_s=(),
        period_s=PERIOD_S,
    )


def test_attribute_reads_reach_the_real_driver_through_any_stack() -> None:
    inner = _CameraLoopback()
    driver = _stack(inner)
    assert driver.camera_mode == "frame stream"  # type: ignore[attr-defined]
    assert driver.last_latency_s == 0.004  # type: ignore[attr-defined]
    run_ticks(driver, 3)
    assert driver.plant_time_s == pytest.approx(3 * PERIOD_S)  # type: ignore[attr-defined]


def test_a_missing_attribute_is_an_attribute_error_and_private_names_are_not_forwarded() -> None:
    driver = _stack(LoopbackDriver())
    assert getattr(driver, "camera_mode", None) is None
    with pytest.raises(AttributeError):
        driver._jacobian  # type: ignore[attr-defined]  # noqa: B018


def test_a_wrapper_keeps_its_own_driver_attributes() -> None:
    inner = LoopbackDriver()
    driver = Drop(inner)
    run_ticks(driver, 4)
    assert driver.stats.reads == inner.stats.reads == 4
    assert driver.state is DriverState.CLOSED
    assert driver.last_command_seq == 3


def test_unwrapped_is_the_innermost_driver_and_a_plain_driver_is_its_own() -> None:
    inner = LoopbackDriver()
    assert _stack(inner).unwrapped is inner
    assert inner.unwrapped is inner


def test_the_name_shows_the_stack_and_lockstep_is_the_inner_drivers() -> None:
    driver = _stack(LoopbackDriver())
    assert driver.name == "Burst(Freeze(CameraDelay(Drop(loopback))))"
    assert driver.lockstep


def test_injected_counts_sums_every_wrapper_in_the_stack_by_name() -> None:
    windows = [(0.04, 0.04)]
    driver = Burst(Drop(LoopbackDriver(), command_rate=1.0), windows_s=windows, period_s=PERIOD_S)
    run_ticks(driver, 6)
    # Burst drops commands 2 and 3; Drop the other 4
    assert driver.injected_counts() == {
        "frames_dropped": 0,
        "commands_dropped": 6,
        "burst_reads": 2,
    }
    assert driver.injected == {"burst_reads": 2, "commands_dropped": 2}
    assert LoopbackDriver().injected_counts() == {}


def test_the_lifecycle_goes_down_the_stack_and_close_closes_the_inner_driver() -> None:
    inner = LoopbackDriver()
    driver = _stack(inner)
    driver.configure()
    assert inner.state is DriverState.INACTIVE
    driver.activate()
    assert inner.state is DriverState.ACTIVE
    driver.write(Command(0, (1.0, 0.0, 0.0), 0.0))
    driver.close()
    assert inner.state is DriverState.CLOSED
    never_configured = LoopbackDriver()
    _stack(never_configured).close()
    assert never_configured.state is DriverState.CLOSED


def test_the_base_wrapper_alone_changes_nothing() -> None:
    plain = run_ticks(LoopbackDriver(noise_px=2.0, seed=1), 20)
    wrapped = run_ticks(DriverWrapper(LoopbackDriver(noise_px=2.0, seed=1)), 20)
    assert plain == wrapped


_IDLE: dict[str, Callable[[Driver], Driver]] = {
    "DriverWrapper": DriverWrapper,
    "CameraDelay": lambda d: CameraDelay(d, period_s=PERIOD_S),
    "CommandDelay": lambda d: CommandDelay(d, period_s=PERIOD_S),
    "Drop": Drop,
    "Duplicate": Duplicate,
    "Reorder": Reorder,
    "Freeze": lambda d: Freeze(d, windows_s=(), period_s=PERIOD_S),
    "Burst": lambda d: Burst(d, windows_s=(), period_s=PERIOD_S),
}


@pytest.mark.parametrize("wrap", _IDLE.values(), ids=_IDLE.keys())
def test_a_wrapper_with_nothing_to_inject_meets_the_driver_contract(
    wrap: Callable[[Driver], Driver],
) -> None:
    check_driver(lambda: wrap(LoopbackDriver()))
