"""Small builders the tests share: a plant service and a driver from a scenario, a fake clock."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from drivers.base import Driver
from drivers.registry import default_registry
from hil_bench.runner.drivers import driver_context
from hil_bench.scenarios.plant import plant_core_from_scenario
from hil_bench.scenarios.schema import Scenario
from hil_bench.server import PlantServerCore, ServiceConfig
from hil_bench.server.session import ServoSession


def core_for(scenario: Scenario, base_dir: Path | None = None, **service: Any) -> PlantServerCore:
    """The plant service of ``scenario``'s plant half; ``service`` overrides its settings
    (``servo_period_s``, ``watchdog_s``, ``max_accel_mm_s2``)."""
    settings = {"servo_period_s": 1.0 / scenario.plant.servo_rate_hz, **service}
    return plant_core_from_scenario(scenario, base_dir, ServiceConfig(**settings))


def driver_for(
    uri: str, scenario: Scenario | None = None, base_dir: Path | None = None, **options: Any
) -> Driver:
    """The UNCONFIGURED driver ``uri`` names, for ``scenario`` (default ``paper-static``),
    with the caller's driver ``options`` (``clock=...``, ``gui=True``)."""
    if scenario is None:
        from hil_bench.scenarios import load_scenario

        scenario, _ = load_scenario("paper-static")
    return default_registry().create(uri, driver_context(scenario, base_dir, options))


class FakeClock:
    """A monotonic clock advanced by hand (no sleeping), s."""

    def __init__(self, now_s: float = 50.0) -> None:
        self.now_s = now_s

    def __call__(self) -> float:
        return self.now_s


def hand_velocities_mm_s(
    session: ServoSession, segments: Sequence[tuple[Sequence[float], int]], period_s: float
) -> npt.NDArray[np.float64]:
    """Hold each ``(velocity mm/s, cycles)`` set-point of ``segments`` on a lockstep
    ``session``, one ``advance(period_s)`` a cycle; the hand's true velocity (n, 3) mm/s,
    one row per cycle (its position change over the cycle)."""
    plant = session.plant
    positions = [plant.hand_position_mm()]
    seq = 0
    for velocity, cycles in segments:
        for _ in range(cycles):
            seq += 1
            session.set_velocity(seq, [float(c) for c in velocity])
            session.advance(period_s)
            positions.append(plant.hand_position_mm())
    return np.asarray(np.diff(np.asarray(positions), axis=0) / period_s)
