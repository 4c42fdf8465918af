"""Which robot base axis, and with which sign, each image axis is paired with.

The two-axis ADRC of eq. (25) drives image x with one control u_x and image y with
another, u_y. A pairing says how those become the Cartesian velocity U (mm/s):
``U[x_axis] = x_sign * u_x`` and ``U[y_axis] = y_sign * u_y``; the effective gains
the ADRC sees are ``J[0, x_axis] * x_sign`` and ``J[1, y_axis] * y_sign`` (px/mm).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hil_bench.errors import ConfigError
from hil_bench.types import Vector3

AXIS_NAMES = ("x", "y", "z")


@dataclass(frozen=True)
class AxisPairing:
    """Image x -> robot axis ``x_axis`` (0, 1, 2 = x, y, z) times ``x_sign``; same for y."""

    x_axis: int = 0
    x_sign: int = 1
    y_axis: int = 1
    y_sign: int = 1

    def __post_init__(self) -> None:
        if self.x_axis not in (0, 1, 2) or self.y_axis not in (0, 1, 2):
            raise ConfigError("pairing axes must be 0, 1 or 2 (x, y, z)")
        if self.x_axis == self.y_axis:
            raise ConfigError("image x and image y must drive different robot axes")
        if self.x_sign not in (-1, 1) or self.y_sign not in (-1, 1):
            raise ConfigError("pairing signs must be +1 or -1")

    @classmethod
    def from_names(cls, x: str, y: str) -> AxisPairing:
        """From strings like ``"+y"``, ``"-x"``: ``AxisPairing.from_names("+x", "-z")``."""

        def parse(text: str) -> tuple[int, int]:
            text = text.strip().lower()
            sign = -1 if text.startswith("-") else 1
            name = text.lstrip("+-")
            if name not in AXIS_NAMES:
                raise ConfigError(f"bad axis name {text!r}; use e.g. '+x', '-y', '+z'")
            return AXIS_NAMES.index(name), sign

        (xa, xs), (ya, ys) = parse(x), parse(y)
        return cls(x_axis=xa, x_sign=xs, y_axis=ya, y_sign=ys)

    def names(self) -> tuple[str, str]:
        """The pairing as ``("+y", "-x")`` style strings."""
        sign = {1: "+", -1: "-"}
        return (
            f"{sign[self.x_sign]}{AXIS_NAMES[self.x_axis]}",
            f"{sign[self.y_sign]}{AXIS_NAMES[self.y_axis]}",
        )

    def to_robot_velocity_mm_s(self, u_x: float, u_y: float) -> Vector3:
        """Controller outputs (mm/s) -> Cartesian hand velocity U (x, y, z) mm/s."""
        velocity = [0.0, 0.0, 0.0]
        velocity[self.x_axis] = float(self.x_sign * u_x)
        velocity[self.y_axis] = float(self.y_sign * u_y)
        return velocity[0], velocity[1], velocity[2]

    def to_controller_mm_s(self, velocity_mm_s: Sequence[float]) -> tuple[float, float]:
        """Cartesian U (x, y, z) mm/s -> the (u_x, u_y) that the pairing would have sent."""
        v = velocity_mm_s
        return float(self.x_sign * v[self.x_axis]), float(self.y_sign * v[self.y_axis])

    def effective_gains_px_per_mm(self, jacobian_px_per_mm: npt.ArrayLike) -> tuple[float, float]:
        """The paired diagonal (J_x, J_y) of a (2, 3) image Jacobian, signs applied."""
        j = np.asarray(jacobian_px_per_mm, dtype=np.float64)
        return float(j[0, self.x_axis] * self.x_sign), float(j[1, self.y_axis] * self.y_sign)


def pairing_from_jacobian(
    jacobian_px_per_mm: npt.ArrayLike, axes: tuple[int, ...] = (0, 1)
) -> AxisPairing:
    """The pairing among ``axes`` (default the work plane's x, y) that maximises the
    smaller of the two paired gains |J_x|, |J_y|, with signs making both positive."""
    j = np.asarray(jacobian_px_per_mm, dtype=np.float64)
    best: tuple[float, int, int] | None = None
    for a, b in itertools.permutations(axes, 2):
        score = min(abs(j[0, a]), abs(j[1, b]))
        if best is None or score > best[0]:
            best = (score, a, b)
    if best is None:
        raise ConfigError("need at least two axes to pair")
    _, a, b = best
    return AxisPairing(
        x_axis=a, x_sign=1 if j[0, a] >= 0 else -1, y_axis=b, y_sign=1 if j[1, b] >= 0 else -1
    )


# Found over each preset's workspace (docs/camera.md, tests/plant/test_pairing.py).
DEFAULT_PAIRINGS: dict[str, AxisPairing] = {
    "overhead": AxisPairing(x_axis=0, x_sign=1, y_axis=1, y_sign=1),
    "workcell": AxisPairing(x_axis=0, x_sign=1, y_axis=1, y_sign=1),
    "paper": AxisPairing(x_axis=1, x_sign=1, y_axis=0, y_sign=-1),
}


def default_pairing(camera_preset: str) -> AxisPairing:
    """The default pairing for a camera preset; raises ConfigError for an unknown one."""
    if camera_preset not in DEFAULT_PAIRINGS:
        raise ConfigError(f"no default pairing for camera preset {camera_preset!r}")
    return DEFAULT_PAIRINGS[camera_preset]
