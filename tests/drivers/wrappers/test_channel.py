"""The camera channel's delivery rule and the command channel's, on their own."""

from drivers.loopback import LoopbackDriver
from drivers.types import Command, Observation, RobotState, RobotStatus
from drivers.wrappers.channel import REFUSED, CameraChannel, CommandChannel


def _obs(seq: int, applied: int = -1) -> Observation:
    state = RobotState((0.0, 0.0, 0.0), (), RobotStatus.POWERED, applied, float("nan"))
    return Observation(seq, 0.02 * seq, (float(seq), 0.0), (0.0, 0.0), robot_state=state)


def test_a_read_delivers_the_latest_arrival_among_those_arrived_since_the_last() -> None:
    camera = CameraChannel()
    camera.send(_obs(0), due=2.0)
    camera.send(_obs(1), due=1.0)
    camera.send(_obs(2), due=5.0)
    assert camera.deliver(2.0, _obs(9, applied=8)).seq == 0  # 1 arrived first, 0 last
    assert camera.deliver(5.0, _obs(9)).seq == 2


def test_a_frame_sent_with_rank_1_wins_over_those_arriving_with_it() -> None:
    camera = CameraChannel()
    camera.send(_obs(3), due=1.0, rank=1)
    camera.send(_obs(4), due=1.0)
    assert camera.deliver(1.0, _obs(4)).seq == 3


def test_with_nothing_arrived_the_last_frame_comes_again_with_the_robot_state_of_now() -> None:
    camera = CameraChannel()
    camera.send(_obs(0), due=0.0)
    camera.deliver(0.0, _obs(0))
    again = camera.deliver(1.0, _obs(5, applied=4))
    assert (again.seq, again.hand_px) == (0, (0.0, 0.0))
    assert again.robot_state.last_applied_seq == 4  # type: ignore[union-attr]


def test_before_any_frame_a_read_has_seq_minus_1_and_no_features() -> None:
    first = CameraChannel().deliver(0.0, _obs(7, applied=3))
    assert (first.seq, first.hand_px, first.target_px, first.frame) == (-1, None, None, None)
    assert first.stamp_s == _obs(7).stamp_s
    assert first.robot_state.last_applied_seq == 3  # type: ignore[union-attr]


def test_commands_are_written_in_due_order_when_due_and_refusals_are_counted() -> None:
    inner = LoopbackDriver()
    counts: dict[str, int] = {}
    commands = CommandChannel(inner, counts)
    with inner:
        commands.send(Command(1, (0.0, 0.0, 0.0), 0.0), due=1.0)
        commands.send(Command(0, (0.0, 0.0, 0.0), 0.0), due=2.0)
        commands.send(Command(2, (0.0, 0.0, 0.0), 0.0), due=3.0)
        commands.flush(0.5)
        assert inner.last_command_seq == -1
        commands.flush(2.0)  # 1, then 0: refused (its seq does not increase)
        assert inner.last_command_seq == 1
        assert counts == {REFUSED: 1}
        commands.clear()
        commands.flush(9.0)
    assert inner.last_command_seq == 1
