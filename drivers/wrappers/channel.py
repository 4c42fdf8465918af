"""The two channels a wrapper acts on, and their delivery rules, written once.

* :class:`CameraChannel` -- frames on their way from the camera. Each
  :meth:`~CameraChannel.deliver` hands on the newest frame among those that
  arrived since the last read (the latest arrival wins; a frame sent with
  ``rank=1`` wins over those arriving with it; older ones arriving with it are
  superseded); if none arrived, the last delivered frame again; before any, an
  observation with ``seq`` -1 and no features. Whatever it delivers carries the
  robot state and truth of the frame captured *now*: the robot's own link is not
  the camera's.
* :class:`CommandChannel` -- commands on their way to the robot. Each is
  written downstream at the first :meth:`~CommandChannel.flush` at or after it
  is due, in due order; one the downstream driver refuses with
  :class:`~hil_bench.errors.LimitError` (its ``seq`` does not increase: a
  duplicate or an overtaken command) is counted, as a real controller refuses it.

"Now" and "due" are in whatever unit the wrapper keeps time in (samples,
seconds, or reads).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Generic, TypeVar

from hil_bench.errors import LimitError

from ..base import Driver
from ..types import Command, Observation

__all__ = ["REFUSED", "CameraChannel", "CommandChannel"]

REFUSED = "commands_refused_downstream"
"""The count of commands the downstream driver refused."""

_T = TypeVar("_T")
_EPS = 1e-9  # a message due at most this much after now has arrived


@dataclass(order=True)
class _InFlight(Generic[_T]):
    """A message on its way; among those arrived, the greatest is the newest arrival."""

    due: float
    rank: int
    order: int
    item: _T = dataclasses.field(compare=False)


class _Queue(Generic[_T]):
    """Messages in flight, ordered by arrival."""

    def __init__(self) -> None:
        self._in_flight: list[_InFlight[_T]] = []
        self._sent = 0

    def send(self, item: _T, due: float, rank: int = 0) -> None:
        self._sent += 1
        self._in_flight.append(_InFlight(due, rank, self._sent, item))

    def arrived(self, now: float) -> list[_InFlight[_T]]:
        """Take out those due by ``now``, in arrival order."""
        if not self._in_flight:
            return []
        arrived = sorted(p for p in self._in_flight if p.due <= now + _EPS)
        if arrived:
            self._in_flight = [p for p in self._in_flight if p.due > now + _EPS]
        return arrived

    def clear(self) -> None:
        self._in_flight.clear()


class CameraChannel:
    """Frames in flight from the camera, and the camera channel's delivery rule."""

    def __init__(self) -> None:
        self._queue: _Queue[Observation] = _Queue()
        #: the frame delivered last (with the robot state of its read); None before any
        self.delivered: Observation | None = None

    def send(self, frame: Observation, due: float, rank: int = 0) -> None:
        """Put ``frame`` on its way; it arrives at ``due``."""
        self._queue.send(frame, due, rank)

    def deliver(self, now: float, captured: Observation) -> Observation:
        """The newest frame arrived by ``now``, else the last one again (see the module)."""
        arrived = self._queue.arrived(now)
        if not arrived:
            return self.again(captured)
        return self.pass_on(arrived[-1].item, captured)

    def pass_on(self, frame: Observation, captured: Observation | None = None) -> Observation:
        """Deliver ``frame`` now (with the robot state and truth of ``captured``)."""
        if captured is not None and captured is not frame:
            frame = dataclasses.replace(
                frame, robot_state=captured.robot_state, truth=captured.truth
            )
        self.delivered = frame
        return frame

    def again(self, captured: Observation) -> Observation:
        """The last delivered frame again, with the robot state and truth of ``captured``.

        Before any frame: ``captured`` with ``seq`` -1 and no features (no
        ``hand_px``, ``target_px`` or frame).
        """
        if self.delivered is None:
            self.delivered = dataclasses.replace(
                captured, seq=-1, hand_px=None, target_px=None, frame=None
            )
        return dataclasses.replace(
            self.delivered, robot_state=captured.robot_state, truth=captured.truth
        )


class CommandChannel:
    """Commands in flight to ``downstream``, written when due; refusals counted.

    Args:
        downstream: the driver the commands go to (the wrapper's ``inner``).
        injected: the wrapper's counts, with a ``commands_refused_downstream`` entry
            that each refusal adds one to.
    """

    def __init__(self, downstream: Driver, injected: dict[str, int]) -> None:
        self._downstream = downstream
        self._queue: _Queue[Command] = _Queue()
        self._injected = injected
        injected.setdefault(REFUSED, 0)

    def send(self, cmd: Command, due: float) -> None:
        """Put ``cmd`` on its way; it is written at the first flush at or after ``due``."""
        self._queue.send(cmd, due)

    def flush(self, now: float) -> None:
        """Write every command due by ``now``, in due order."""
        for pending in self._queue.arrived(now):
            self.forward(pending.item)

    def forward(self, cmd: Command) -> bool:
        """Write ``cmd`` downstream now; False (and counted) if it is refused."""
        try:
            self._downstream.write(cmd)
        except LimitError:  # a duplicate or an overtaken command: refused downstream
            self._injected[REFUSED] += 1
            return False
        return True

    def clear(self) -> None:
        """Forget the commands in flight (on deactivate)."""
        self._queue.clear()
