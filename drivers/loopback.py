"""The loopback driver: an ideal image-space plant, the everyday test double.

Like python-can's ``virtual`` bus or ros2_control's mock hardware, it mirrors
each command into the next observation. The plant is the paper's image-space
model with a constant Jacobian::

    p(t + h) = p(t) + h * (J u + w)        p, w in px and px/s, u in mm/s, J in px/mm
    hand_mm(t + h) = hand_mm(t) + h * u

It runs in lockstep only: plant time moves by exactly ``period_s`` on each
``advance(period_s)`` and never otherwise. A command written in a tick is
applied from the next ``advance`` on and held (zero-order hold) until the next
command; ``deactivate`` zeroes it. The observed hand position carries uniform
noise in ``[-noise_px, +noise_px]`` per axis from a seeded generator, so a run
is deterministic for a seed. ``robot_state.joints_rad`` is empty: this is a
Cartesian double with no joints.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from hil_bench.errors import ConfigError

from .base import Driver
from .registry import DriverSpec
from .types import Command, FrameU8, Observation, PixelXY, RobotState, RobotStatus, Truth, Vector3

__all__ = ["DEFAULT_JACOBIAN_PX_PER_MM", "LoopbackDriver"]

DEFAULT_JACOBIAN_PX_PER_MM: tuple[Vector3, Vector3] = ((0.8, 0.1, 0.05), (-0.1, 0.6, 0.05))
"""A well-conditioned Jacobian with the paper's magnitudes (0.4-0.9 px/mm), px/mm."""

_OPTION_TYPES: Mapping[str, Callable[[str], Any]] = {"seed": int, "noise_px": float}
_ZERO3: Vector3 = (0.0, 0.0, 0.0)


class LoopbackDriver(Driver):
    """Lockstep image-space plant ``p' = J u + w`` with seeded measurement noise.

    Args:
        jacobian_px_per_mm: true 2x3 image Jacobian ``J``, px/mm.
        hand_px: initial hand image position, px.
        target_px: static target image position, px (ignored with ``target_path``).
        hand_mm: initial hand position in the base frame, mm.
        disturbance_px_s: constant image-space disturbance ``w``, px/s.
        noise_px: half-width of the uniform noise on the observed hand, px (>= 0).
        seed: seed of the noise generator.
        target_path: optional ``plant_time_s -> target_px`` for a moving target.
        frame_shape_hw: if given, each observation carries a black ``(H, W, 3)``
            ``uint8`` frame of this ``(H, W)`` (for pass-through tests).
    """

    name = "loopback"

    def __init__(
        self,
        *,
        jacobian_px_per_mm: tuple[Vector3, Vector3] = DEFAULT_JACOBIAN_PX_PER_MM,
        hand_px: PixelXY = (0.0, 0.0),
        target_px: PixelXY = (200.0, -100.0),
        hand_mm: Vector3 = _ZERO3,
        disturbance_px_s: PixelXY = (0.0, 0.0),
        noise_px: float = 0.0,
        seed: int = 0,
        target_path: Callable[[float], PixelXY] | None = None,
        frame_shape_hw: tuple[int, int] | None = None,
    ) -> None:
        super().__init__()
        rows = tuple(tuple(float(v) for v in row) for row in jacobian_px_per_mm)
        if len(rows) != 2 or any(len(r) != 3 for r in rows):
            raise ConfigError(f"jacobian_px_per_mm = {jacobian_px_per_mm!r}: must be 2x3")
        _require_finite("jacobian_px_per_mm", rows[0] + rows[1])
        _require_finite("hand_px", hand_px, 2)
        _require_finite("target_px", target_px, 2)
        _require_finite("hand_mm", hand_mm, 3)
        _require_finite("disturbance_px_s", disturbance_px_s, 2)
        if not (math.isfinite(noise_px) and noise_px >= 0.0):
            raise ConfigError(f"noise_px = {noise_px!r}: must be finite and >= 0")
        if frame_shape_hw is not None and (len(frame_shape_hw) != 2 or min(frame_shape_hw) < 1):
            raise ConfigError(f"frame_shape_hw = {frame_shape_hw!r}: must be (H, W), both >= 1")
        self._jacobian: tuple[Vector3, Vector3] = (
            (rows[0][0], rows[0][1], rows[0][2]),
            (rows[1][0], rows[1][1], rows[1][2]),
        )
        self._target_px = (float(target_px[0]), float(target_px[1]))
        self._disturbance_px_s = (float(disturbance_px_s[0]), float(disturbance_px_s[1]))
        self._noise_px = float(noise_px)
        self._target_path = target_path
        self._frame_shape_hw = frame_shape_hw
        self._rng = random.Random(seed)
        self._plant_time_s = 0.0
        self._seq = -1
        self._hand_px = [float(hand_px[0]), float(hand_px[1])]
        self._hand_mm = [float(v) for v in hand_mm]
        self._held_mm_s: Vector3 = _ZERO3  # applied from the next advance on
        self._applied_mm_s: Vector3 = _ZERO3  # applied over the last advance
        self._pending: Command | None = None
        self._applied_seq = -1
        self._applied_stamp_s = math.nan
        self._status = RobotStatus.NONE

    @classmethod
    def from_spec(cls, spec: DriverSpec, **kwargs: Any) -> LoopbackDriver:
        """``loopback?seed=3&noise_px=5``: options ``seed`` (int) and ``noise_px`` (float).

        Given a ``scenario`` (as ``hil-bench run`` does), the hand starts at its
        ``plant.hand_start_px``, a static target is placed at its position, and
        the run's seed seeds the noise; other targets and the plant's robot and
        camera mean nothing to this ideal image-space double.
        """
        if spec.host is not None or spec.path:
            raise ConfigError(f"driver URI {spec.uri!r}: loopback takes no address")
        scenario = kwargs.pop("scenario", None)
        kwargs.pop("base_dir", None)
        if scenario is not None:
            kwargs.setdefault("hand_px", scenario.plant.hand_start_px)
            kwargs.setdefault("seed", scenario.run.seed)
            if scenario.plant.target.kind == "static":
                kwargs.setdefault("target_px", scenario.plant.target.position_px)
        for key, text in spec.options.items():
            convert = _OPTION_TYPES.get(key)
            if convert is None:
                raise ConfigError(f"driver URI {spec.uri!r}: unknown option {key!r}")
            try:
                kwargs[key] = convert(text)
            except ValueError:
                raise ConfigError(f"driver URI {spec.uri!r}: option {key}={text!r}") from None
        return cls(**kwargs)

    @property
    def lockstep(self) -> bool:
        """Always True: plant time moves only on ``advance``."""
        return True

    @property
    def plant_time_s(self) -> float:
        """Simulated time, s."""
        return self._plant_time_s

    # -- hooks -------------------------------------------------------------------------------

    def _configure(self) -> None:
        self._status = RobotStatus.POWERED

    def _activate(self) -> None:
        self._status = RobotStatus.POWERED | RobotStatus.ENABLED

    def _deactivate(self) -> None:
        self._held_mm_s = _ZERO3
        self._pending = None
        self._status = RobotStatus.POWERED

    def _close(self) -> None:
        self._status = RobotStatus.NONE

    def _write(self, cmd: Command) -> None:
        self._pending = cmd

    def _advance(self, period_s: float) -> None:
        if self._pending is not None:
            self._held_mm_s = self._pending.velocity_mm_s
            self._applied_seq = self._pending.seq
            self._applied_stamp_s = self._plant_time_s
            self._pending = None
        ux, uy, uz = self._applied_mm_s = self._held_mm_s
        (j11, j12, j13), (j21, j22, j23) = self._jacobian
        wx, wy = self._disturbance_px_s
        self._hand_px[0] += period_s * (j11 * ux + j12 * uy + j13 * uz + wx)
        self._hand_px[1] += period_s * (j21 * ux + j22 * uy + j23 * uz + wy)
        self._hand_mm[0] += period_s * ux
        self._hand_mm[1] += period_s * uy
        self._hand_mm[2] += period_s * uz
        self._plant_time_s += period_s

    def _read(self) -> Observation:
        self._seq += 1
        true_px = (self._hand_px[0], self._hand_px[1])
        n = self._noise_px
        if n > 0.0:
            hand_px = (
                true_px[0] + self._rng.uniform(-n, n),
                true_px[1] + self._rng.uniform(-n, n),
            )
        else:
            hand_px = true_px
        t = self._plant_time_s
        target = self._target_path(t) if self._target_path is not None else self._target_px
        frame: FrameU8 | None = None
        if self._frame_shape_hw is not None:
            frame = np.zeros((*self._frame_shape_hw, 3), dtype=np.uint8)
        return Observation(
            seq=self._seq,
            stamp_s=t,
            hand_px=hand_px,
            target_px=(float(target[0]), float(target[1])),
            frame=frame,
            robot_state=RobotState(
                hand_mm=(self._hand_mm[0], self._hand_mm[1], self._hand_mm[2]),
                joints_rad=(),
                status=self._status,
                last_applied_seq=self._applied_seq,
                last_applied_stamp_s=self._applied_stamp_s,
            ),
            truth=Truth(
                hand_px_true=true_px,
                jacobian_px_per_mm=self._jacobian,
                applied_velocity_mm_s=self._applied_mm_s,
                target_px_true=(float(target[0]), float(target[1])),
            ),
        )


def _require_finite(name: str, values: tuple[float, ...], length: int | None = None) -> None:
    if length is not None and len(values) != length:
        raise ConfigError(f"{name} = {values!r}: must have {length} components")
    if not all(math.isfinite(float(v)) for v in values):
        raise ConfigError(f"{name} = {values!r}: every component must be finite")
