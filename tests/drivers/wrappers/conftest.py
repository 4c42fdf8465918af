"""Shared plant for the wrapper tests: the loopback double, a tick runner."""

from __future__ import annotations

from drivers.base import Driver
from drivers.loopback import LoopbackDriver
from drivers.types import Command, Observation
from tests.helpers import FakeClock

PERIOD_S = 0.02


def run_ticks(driver: Driver, ticks: int, clock: FakeClock | None = None) -> list[Observation]:
    """Run ``ticks`` loop ticks (read, write command ``k``, advance) inside ``with driver``;
    with a fake ``clock``, move it one period per tick."""
    observations = []
    with driver:
        for k in range(ticks):
            observations.append(driver.read())
            driver.write(Command(k, (1.0, 0.0, 0.0), k * PERIOD_S))
            driver.advance(PERIOD_S)
            if clock is not None:
                clock.now_s += PERIOD_S
    return observations


def seqs(observations: list[Observation]) -> list[int]:
    return [o.seq for o in observations]


def applied(observations: list[Observation]) -> list[int]:
    """``robot_state.last_applied_seq`` of each observation."""
    return [o.robot_state.last_applied_seq for o in observations]  # type: ignore[union-attr]


class RealTimeLoopback(LoopbackDriver):
    """The loopback plant, reporting itself real-time so wrappers keep seconds."""

    @property
    def lockstep(self) -> bool:
        return False
