"""Drop: frames and commands lost on the way, each counted."""

import pytest

from drivers.loopback import LoopbackDriver
from drivers.types import Command
from drivers.wrappers import Drop
from hil_bench.errors import ConfigError
from tests.drivers.wrappers.conftest import PERIOD_S, applied, run_ticks, seqs


def test_command_drops_are_counted_and_never_reach_the_robot() -> None:
    driver = Drop(LoopbackDriver(), command_rate=0.3, seed=3)
    seen = set()
    with driver:
        for k in range(200):
            seen.add(driver.read().robot_state.last_applied_seq)  # type: ignore[union-attr]
            driver.write(Command(k, (1.0, 0.0, 0.0), k * PERIOD_S))
            driver.advance(PERIOD_S)
        seen.add(driver.read().robot_state.last_applied_seq)  # type: ignore[union-attr]
    never_applied = [k for k in range(200) if k not in seen]
    assert driver.injected["commands_dropped"] == len(never_applied)
    assert 30 < driver.injected["commands_dropped"] < 90
    assert driver.injected["frames_dropped"] == 0


def test_a_dropped_frame_repeats_the_last_one_and_reads_as_stale() -> None:
    driver = Drop(LoopbackDriver(), frame_rate=0.2, seed=4)
    observations = run_ticks(driver, 300)
    dropped = driver.injected["frames_dropped"]
    assert 30 < dropped < 90
    assert driver.stats.stale == dropped
    fresh = [k for k, s in enumerate(seqs(observations)) if s == k]
    assert len(fresh) == 300 - dropped  # every other read is the frame of its own tick
    assert applied(observations)[-1] == 298  # commands all get through


def test_drops_repeat_for_a_seed_and_the_channels_draw_apart() -> None:
    def run(**kwargs: float) -> tuple[list[int], list[int]]:
        observations = run_ticks(Drop(LoopbackDriver(), seed=9, **kwargs), 100)
        return seqs(observations), applied(observations)

    frames_only, both, both_again = (
        run(frame_rate=0.3),
        run(frame_rate=0.3, command_rate=0.3),
        run(frame_rate=0.3, command_rate=0.3),
    )
    assert both == both_again
    assert frames_only[0] == both[0]  # dropping commands too leaves the frame drops as they were


@pytest.mark.parametrize("rate", [-0.1, 1.5, float("nan")])
def test_a_rate_outside_0_to_1_is_refused(rate: float) -> None:
    with pytest.raises(ConfigError, match="frame_rate"):
        Drop(LoopbackDriver(), frame_rate=rate)
