"""Fault and delay injection as small wrappers that compose, after Gymnasium's.

Each wrapper is a :class:`~drivers.base.Driver` around another driver and does
one thing, on one or both of the channels a real cell has: the **camera
channel** (an observation's image features and frame, with its ``seq`` and
capture ``stamp_s``) and the **command channel** (velocity set-points to the
robot). The robot state and ground truth of each observation are always the
current ones, and the wrapped driver is read on every read, so a lockstep plant
and its noise advance exactly as without faults.

* :class:`CameraDelay` -- frames arrive ``latency_s`` plus a jitter after capture;
* :class:`CommandDelay` -- commands reach the robot ``latency_s`` plus a jitter later;
* :class:`Drop` -- frames and commands lost;
* :class:`Duplicate` -- frames and commands delivered twice;
* :class:`Reorder` -- two consecutive frames (commands) swapped;
* :class:`Freeze` -- the camera repeats its frame for windows of time;
* :class:`Burst` -- nothing gets through, either way, for windows of time.

Durations are seconds; in lockstep they must be whole samples and each
``advance`` is one sample (:mod:`.timebase`); in real time they are seconds on an
injected monotonic clock, and a delayed message is delivered at the first
``read``/``write``/``advance`` after it is due. The delivery rules live in
:mod:`.channel`; what the wrappers of one kind share in their bases:
:class:`DelayWrapper` (the two delays), :class:`RateWrapper` (drop, duplicate,
reorder), :class:`WindowedWrapper` (freeze, burst). Each wrapper draws from its
own generators, seeded from its ``seed`` and its name (:mod:`.draws`), so a run
is deterministic for a seed. This package knows nothing of scenarios:
``hil_bench.runner.faults.wrap_faults`` maps a scenario's ``[faults]`` table onto
a stack of these.
"""

from .base import DriverWrapper
from .burst import Burst
from .camera_delay import CameraDelay
from .command_delay import CommandDelay
from .delay import DelayWrapper
from .drop import Drop
from .duplicate import Duplicate
from .freeze import Freeze
from .rates import RateWrapper
from .reorder import Reorder
from .windows import WindowedWrapper

__all__ = [
    "Burst",
    "CameraDelay",
    "CommandDelay",
    "DelayWrapper",
    "DriverWrapper",
    "Drop",
    "Duplicate",
    "Freeze",
    "RateWrapper",
    "Reorder",
    "WindowedWrapper",
]
