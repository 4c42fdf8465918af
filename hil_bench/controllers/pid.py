"""PID in image space, one loop per image axis, with anti-windup.

Each image axis's control (mm/s) is ``kp e + ki I + kd D`` with ``e = p* - p`` (px),
the derivative taken on the measurement (``-dp/dt``, so a target jump does not kick)
through a first-order filter of ``derivative_filter_s``, and the integral frozen while
the output is at ``u_max_mm_s`` and the error would push it further (conditional
integration). The two controls go onto robot axes through the start's axis map, as
the ADRC's do, so every gain is positive.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from hil_bench.controllers.law import AxisMap, LawParams, LawStart, PairedLaw
from hil_bench.controllers.pairing import AxisPairing
from hil_bench.types import JacobianRows, PixelXY, Vector3

__all__ = ["PidLaw", "PidParams"]


@dataclass(frozen=True)
class PidParams(LawParams):
    """Per-axis PID gains (both image axes alike)."""

    kp_mm_s_per_px: float = 1.0
    ki_mm_s2_per_px: float = 0.0
    """the integral gain, (mm/s) per (px s)."""
    kd_mm_per_px: float = 0.0
    """the derivative gain, (mm/s) per (px/s)."""
    derivative_filter_s: float = 0.05
    u_max_mm_s: float = 300.0

    def __post_init__(self) -> None:
        self._check(
            kp_mm_s_per_px=(0.0, 1000.0, True),
            ki_mm_s2_per_px=(0.0, 1000.0, True),
            kd_mm_per_px=(0.0, 1000.0, True),
            derivative_filter_s=(0.0, 10.0, True),
            u_max_mm_s=(0.0, 5000.0, False),
        )


class _AxisPid:
    __slots__ = ("d", "integral", "last_y", "params", "u")

    def __init__(self, params: PidParams) -> None:
        self.params = params
        self.integral = 0.0
        self.d = 0.0
        self.last_y: float | None = None
        self.u = 0.0

    def step(self, r: float, y: float, dt_s: float) -> float:
        params = self.params
        e = r - y
        if self.last_y is not None and dt_s > 0.0:
            raw = -(y - self.last_y) / dt_s
            tau = params.derivative_filter_s
            self.d += (dt_s / (tau + dt_s)) * (raw - self.d)
        self.last_y = y
        u_max = params.u_max_mm_s
        unclamped = params.kp_mm_s_per_px * e + params.ki_mm_s2_per_px * self.integral
        unclamped += params.kd_mm_per_px * self.d
        u = max(-u_max, min(u_max, unclamped))
        if u == unclamped or (u > 0.0) != (e > 0.0):  # anti-windup: conditional integration
            self.integral += e * dt_s
        self.u = u
        return u


class PidLaw(PairedLaw):
    """Two image-axis PIDs through the axis map."""

    kind: ClassVar[str] = "pid"

    def __init__(self, params: PidParams) -> None:
        self.params = params
        self.axis_map: AxisMap = AxisPairing()
        self.period_s = 0.0
        self._x, self._y = _AxisPid(params), _AxisPid(params)
        self._elapsed_s = 0.0
        self.gains_px_per_mm = (0.9, 0.9)

    def start(self, start: LawStart) -> None:
        self.axis_map = start.axis_map
        self.period_s = start.period_s
        if start.gains_px_per_mm is not None:
            self.gains_px_per_mm = start.gains_px_per_mm
        self._x, self._y = _AxisPid(self.params), _AxisPid(self.params)
        self._elapsed_s = 0.0

    def step(
        self,
        target_px: PixelXY,
        hand_px: PixelXY,
        robot_hand_mm: Vector3 | None = None,
        true_jacobian: JacobianRows | None = None,
    ) -> Vector3:
        dt_s = self._elapsed_s + self.period_s
        self._elapsed_s = 0.0
        u_x = self._x.step(target_px[0], hand_px[0], dt_s)
        u_y = self._y.step(target_px[1], hand_px[1], dt_s)
        return self.axis_map.to_robot_velocity_mm_s(u_x, u_y)

    def hold(self, applied_mm_s: Vector3) -> None:
        self._elapsed_s += self.period_s
        self._x.u, self._y.u = self.axis_map.to_controller_mm_s(applied_mm_s)

    @property
    def controls_mm_s(self) -> tuple[float, float]:
        return self._x.u, self._y.u

    @property
    def model_gains_px_per_mm(self) -> tuple[float, float]:
        return self.gains_px_per_mm

    @property
    def limits_mm_s(self) -> tuple[float, float]:
        return self.params.u_max_mm_s, self.params.u_max_mm_s

    def describe(self) -> dict[str, Any]:
        return {"kind": self.kind, "params": self.params.to_dict()}
