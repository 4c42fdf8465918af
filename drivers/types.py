"""The messages that cross the driver boundary, one tick at a time.

Per tick the loop reads one :class:`Observation` from a driver and writes one
:class:`Command` to it. All are frozen, slotted dataclasses of plain floats and
tuples (cheap to build every tick); only :attr:`Observation.frame` is a numpy
array.

Conventions (the paper's, see ``docs/drivers.md``):

* image positions are in pixels with the origin at the image centre, ``(u, v)``;
* hand positions and velocities are Cartesian, in the robot base frame, in mm
  and mm/s, ``(x, y, z)``;
* times are seconds; a driver's ``stamp_s`` is on the *plant's* time axis
  (lockstep: simulated time from 0; real time: the plant's clock), a command's
  ``stamp_s`` on the *loop's* time axis (see :mod:`hil_bench.runtime.loop`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from hil_bench.types import FrameU8, JacobianRows, PixelXY, RobotStatus, Vector3

__all__ = ["Command", "Observation", "RobotState", "Truth"]


@dataclass(frozen=True, slots=True)
class RobotState:
    """What the robot reports about itself with an observation.

    Attributes:
        hand_mm: hand (marker) position ``(x, y, z)`` in the base frame, mm.
        joints_rad: the driven joints' positions, rad (prismatic joints in m, as
            PyBullet and the URDF give them); empty where the robot reports none.
        status: :class:`RobotStatus` bit flags.
        last_applied_seq: ``seq`` of the last :class:`Command` the plant
            applied; ``-1`` before the first.
        last_applied_stamp_s: plant time at which that command started to be
            applied, s; ``nan`` before the first.
        time_s: the robot's (plant's) clock at this report, s; ``nan`` where it does
            not say. Against the observation's ``stamp_s`` (the camera frame's capture
            time) it gives the frame's age at use.
    """

    hand_mm: Vector3
    joints_rad: tuple[float, ...]
    status: RobotStatus
    last_applied_seq: int
    last_applied_stamp_s: float
    time_s: float = math.nan


@dataclass(frozen=True, slots=True)
class Truth:
    """Ground truth only a simulation knows, for diagnostics and logs.

    A controller must never read it; telemetry may.

    Attributes:
        hand_px_true: the hand's noise-free image position, px.
        jacobian_px_per_mm: the true image Jacobian, 2x3 as rows
            ``((du/dx, du/dy, du/dz), (dv/dx, dv/dy, dv/dz))``, px/mm.
        applied_velocity_mm_s: the hand velocity the plant actually applied
            over the last period (after any clamping), mm/s.
        target_px_true: the target's true image position, px; None where the
            source does not know it (the measured target is then the best there is).
    """

    hand_px_true: PixelXY
    jacobian_px_per_mm: JacobianRows
    applied_velocity_mm_s: Vector3
    target_px_true: PixelXY | None = None


@dataclass(frozen=True, slots=True)
class Observation:
    """One sample from the plant.

    Attributes:
        seq: sample number; strictly increasing over a driver's reads.
        stamp_s: plant time of the sample, s; never decreases.
        hand_px: hand image position, px; ``None`` when the driver delivers a
            frame to detect it in (or the marker is not visible).
        target_px: target image position, px; ``None`` as for ``hand_px``.
        frame: camera frame, ``uint8`` ``(H, W, 3)``; ``None`` in analytic
            mode. Excluded from ``==`` (compare frames with numpy).
        robot_state: what the robot reports; ``None`` if it reports nothing.
        truth: simulation ground truth; ``None`` for real hardware.
    """

    seq: int
    stamp_s: float
    hand_px: PixelXY | None = None
    target_px: PixelXY | None = None
    frame: FrameU8 | None = field(default=None, compare=False, repr=False)
    robot_state: RobotState | None = None
    truth: Truth | None = None


@dataclass(frozen=True, slots=True)
class Command:
    """One hand-velocity set-point.

    Attributes:
        seq: command number; strictly increasing over a driver's writes.
        velocity_mm_s: hand velocity ``(x, y, z)`` in the base frame, mm/s;
            every component finite.
        stamp_s: when the command was issued, on the loop's time axis, s.
    """

    seq: int
    velocity_mm_s: Vector3
    stamp_s: float
