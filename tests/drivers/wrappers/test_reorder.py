"""Reorder: two consecutive frames or commands swapped on the way."""

from drivers.loopback import LoopbackDriver
from drivers.types import Command
from drivers.wrappers import Reorder
from tests.drivers.wrappers.conftest import PERIOD_S, applied, run_ticks, seqs


def test_a_held_back_frame_arrives_after_its_successor_and_supersedes_it() -> None:
    driver = Reorder(LoopbackDriver(), frame_rate=1.0)
    observations = run_ticks(driver, 8)
    # frame 0 held back behind frame 1, both arrive at read 1, frame 0 last; and so on
    assert seqs(observations) == [-1, 0, 0, 2, 2, 4, 4, 6]
    assert driver.injected["frames_reordered"] == 4
    assert driver.stats.stale == 4


def test_a_held_back_command_arrives_after_its_successor_and_is_refused() -> None:
    driver = Reorder(LoopbackDriver(), command_rate=1.0)
    observations = run_ticks(driver, 8)
    assert applied(observations) == [-1, -1, 1, 1, 3, 3, 5, 5]
    assert driver.injected["commands_reordered"] == 4
    assert driver.injected["commands_refused_downstream"] == 4


def test_reordered_commands_are_all_refused_downstream() -> None:
    driver = Reorder(LoopbackDriver(), command_rate=0.1, seed=3)
    with driver:
        for k in range(200):
            driver.read()
            driver.write(Command(k, (1.0, 0.0, 0.0), k * PERIOD_S))
            driver.advance(PERIOD_S)
        injected = driver.injected
    held = injected["commands_reordered"] - injected["commands_refused_downstream"]
    assert injected["commands_reordered"] > 5
    assert held in (0, 1)  # only a command held back at the very end is not released


def test_a_command_still_held_on_deactivate_is_forgotten() -> None:
    inner = LoopbackDriver()
    with Reorder(inner, command_rate=1.0) as driver:
        driver.write(Command(0, (1.0, 0.0, 0.0), 0.0))
        driver.deactivate()
        driver.activate()
        driver.write(Command(1, (1.0, 0.0, 0.0), 0.0))  # held in its turn
        driver.write(Command(2, (1.0, 0.0, 0.0), 0.0))
    assert inner.stats.writes == 1
    assert inner.stats.refused == 1  # 1 arrived after 2: refused, 0 never arrived
