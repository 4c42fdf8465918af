"""Burst: for a window nothing gets through, frames nor commands."""

from drivers.loopback import LoopbackDriver
from drivers.wrappers import Burst
from tests.drivers.wrappers.conftest import PERIOD_S, applied, run_ticks, seqs


def test_a_burst_stops_frames_and_commands_for_its_window() -> None:
    driver = Burst(LoopbackDriver(), windows_s=[(0.04, 0.06)], period_s=PERIOD_S)
    observations = run_ticks(driver, 8)
    assert seqs(observations) == [0, 1, 1, 1, 1, 5, 6, 7]
    assert driver.injected == {"burst_reads": 3, "commands_dropped": 3}
    # commands 2, 3, 4 were lost: the robot holds command 1 until command 5 applies
    assert applied(observations) == [-1, 0, 1, 1, 1, 1, 5, 6]


def test_a_burst_before_the_first_frame_delivers_no_features() -> None:
    first = run_ticks(Burst(LoopbackDriver(), windows_s=[(0.0, 0.02)], period_s=PERIOD_S), 2)
    assert (first[0].seq, first[0].hand_px) == (-1, None)
    assert first[1].seq == 1
