"""The project's shared type aliases and the robot's status bits: the one place they live.

Conventions (the paper's; see ``docs/drivers.md``):

* image positions are pixels with the origin at the image centre, ``(u, v)``;
* hand positions and velocities are Cartesian in the robot base frame, mm and mm/s;
* an image Jacobian is two rows of three, ``((du/dx, du/dy, du/dz), (dv/dx, dv/dy, dv/dz))``,
  px/mm.
"""

from __future__ import annotations

from enum import IntFlag

import numpy as np
import numpy.typing as npt

__all__ = ["FloatArray", "FrameU8", "JacobianRows", "PixelXY", "RobotStatus", "Vector3"]

PixelXY = tuple[float, float]
"""An image position ``(u, v)`` in px, origin at the image centre."""

Vector3 = tuple[float, float, float]
"""A Cartesian vector ``(x, y, z)`` in the robot base frame (mm or mm/s)."""

JacobianRows = tuple[Vector3, Vector3]
"""A 2x3 image Jacobian as two rows of plain floats, px/mm."""

FloatArray = npt.NDArray[np.float64]
"""A numpy array of float64 (shapes are given where it is used)."""

FrameU8 = npt.NDArray[np.uint8]
"""A camera frame: ``uint8`` array of shape ``(H, W, 3)``, RGB."""


class RobotStatus(IntFlag):
    """Status bits a robot (or its simulation) reports.

    ``NONE`` is "powered off, nothing to report". The bits mirror what a real
    cell reports: power, whether motion commands are accepted, whether the
    command watchdog stopped the robot, whether a joint or workspace limit is
    clamping the motion, and a latched fault.
    """

    NONE = 0
    POWERED = 1
    ENABLED = 2
    WATCHDOG_STOP = 4
    LIMIT_ACTIVE = 8
    FAULT = 16
