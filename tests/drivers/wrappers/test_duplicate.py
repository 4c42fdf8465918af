"""Duplicate: a frame or a command delivered twice; the robot refuses the second command."""

from drivers.loopback import LoopbackDriver
from drivers.wrappers import Duplicate
from tests.drivers.wrappers.conftest import applied, run_ticks, seqs


def test_a_duplicated_frame_arrives_again_with_the_next_and_supersedes_it() -> None:
    driver = Duplicate(LoopbackDriver(), frame_rate=1.0)
    observations = run_ticks(driver, 6)
    # every frame arrives twice: the copy of frame k wins over frame k + 1 at read k + 1
    assert seqs(observations) == [0, 0, 1, 2, 3, 4]
    assert driver.stats.stale == 1
    assert driver.injected["frames_duplicated"] == 6
    assert applied(observations) == [-1, 0, 1, 2, 3, 4]  # the robot state is current


def test_duplicated_frames_show_as_stale_observations() -> None:
    driver = Duplicate(LoopbackDriver(), frame_rate=0.1, seed=3)
    run_ticks(driver, 300)
    assert driver.injected["frames_duplicated"] > 10
    assert 0 < driver.stats.stale <= driver.injected["frames_duplicated"]


def test_every_duplicated_command_is_refused_by_the_robot_side() -> None:
    driver = Duplicate(LoopbackDriver(), command_rate=0.2, seed=3)
    observations = run_ticks(driver, 200)
    injected = driver.injected
    assert injected["commands_duplicated"] > 20
    assert injected["commands_refused_downstream"] == injected["commands_duplicated"]
    assert driver.unwrapped.stats.refused == injected["commands_duplicated"]
    assert applied(observations) == [-1, *range(199)]  # the originals all apply
