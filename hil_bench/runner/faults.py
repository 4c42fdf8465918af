"""A scenario's ``[faults]`` table as a stack of driver wrappers (``docs/timing.md``).

The wrappers (:mod:`drivers.wrappers`) take plain seconds, rates and windows and
know nothing of scenarios; :func:`wrap_faults` converts the table's durations
(whole samples or ms/s) to seconds and stacks only the wrappers it needs,
outermost first::

    Burst > Freeze > CameraDelay > CommandDelay > Duplicate > Reorder > Drop > driver

So a frame is dropped, swapped or duplicated as it is captured and then delayed;
a command is delayed and then dropped, swapped or duplicated on its way into the
robot (whose refusals of duplicates and swapped commands are counted); freezes
and bursts act where the loop reads and writes. Every wrapper gets the one seed
and draws from generators of its own derived from it.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from drivers.base import Driver
from drivers.wrappers import (
    Burst,
    CameraDelay,
    CommandDelay,
    Drop,
    Duplicate,
    Freeze,
    Reorder,
)
from hil_bench.errors import ConfigError
from hil_bench.scenarios.schema import Duration, FaultsSpec, WindowSpec

__all__ = ["wrap_faults"]


def wrap_faults(
    driver: Driver,
    faults: FaultsSpec,
    *,
    period_s: float,
    seed: int,
    start_s: float = 0.0,
    clock: Callable[[], float] = time.monotonic,
) -> Driver:
    """``driver`` inside the wrappers that ``faults`` asks for; ``driver`` itself if none.

    Args:
        driver: the driver that talks to the plant (UNCONFIGURED; the stack owns it).
        faults: the scenario's ``[faults]`` table.
        period_s: the loop's sampling period, s (converts samples and seconds).
        seed: seed of the random draws (``faults.seed`` wins when set).
        start_s: run time at which the windows' clock starts, s (the approach's start,
            after the probe).
        clock: monotonic seconds, for real-time drivers (injectable).

    Raises:
        ConfigError: a duration is not a whole number of periods in lockstep.
    """
    if faults.seed is not None:
        seed = faults.seed

    def seconds(duration: Duration) -> float:
        return duration.seconds(period_s)

    def windows(specs: list[WindowSpec]) -> list[tuple[float, float]]:
        return [(start_s + seconds(w.start), seconds(w.length)) for w in specs]

    try:
        if faults.frame_drop_rate or faults.command_drop_rate:
            driver = Drop(
                driver,
                frame_rate=faults.frame_drop_rate,
                command_rate=faults.command_drop_rate,
                seed=seed,
            )
        if faults.reorder_rate:
            rate = faults.reorder_rate
            driver = Reorder(driver, frame_rate=rate, command_rate=rate, seed=seed)
        if faults.duplicate_rate:
            rate = faults.duplicate_rate
            driver = Duplicate(driver, frame_rate=rate, command_rate=rate, seed=seed)
        if faults.command_latency.amount or faults.command_jitter.amount:
            driver = CommandDelay(
                driver,
                latency_s=seconds(faults.command_latency),
                jitter_s=seconds(faults.command_jitter),
                period_s=period_s,
                seed=seed,
                clock=clock,
            )
        if faults.camera_latency.amount or faults.camera_jitter.amount:
            driver = CameraDelay(
                driver,
                latency_s=seconds(faults.camera_latency),
                jitter_s=seconds(faults.camera_jitter),
                period_s=period_s,
                seed=seed,
                clock=clock,
            )
        if faults.freeze:
            driver = Freeze(
                driver, windows_s=windows(faults.freeze), period_s=period_s, clock=clock
            )
        if faults.burst:
            driver = Burst(driver, windows_s=windows(faults.burst), period_s=period_s, clock=clock)
    except ConfigError as exc:
        raise ConfigError(f"faults: {exc}") from None
    return driver
