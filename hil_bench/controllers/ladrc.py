"""The linear ADRC most users would pick today: first order, bandwidth-parametrised.

Per image axis the plant is taken as ``p' = b0 u + f`` (``f`` the total disturbance,
as the paper's eq. 25 has it). Gao's linear ESO with observer bandwidth
``omega_o = k_eso * omega_c`` (both observer poles there: ``beta1 = 2 omega_o``,
``beta2 = omega_o^2``) estimates ``z1 ~ p`` and ``z2 ~ f``, and the control
``u = (omega_c (p* - z1) - z2) / b0``, saturated at ``u_max_mm_s``, makes the loop the
first-order ``p' = omega_c (p* - p)`` (Gao, "Scaling and bandwidth-parameterization
based controller tuning", 2003). The ESO is stepped by the forward Euler rule at the
sampling period with the control actually applied, so saturation does not wind it up.
There is no tracking differentiator: the reference is the target as measured.

``b0`` is the image's response to each control through the start's axis map: the
probe's measured gain where a probe ran (``b0_px_per_mm = 0``, the default), else the
given value. ``tests/controllers/test_baselines.py`` checks this law against
``pyadrc``'s. On a tick without a fresh observation the ESO predicts over the period
with the control that ran (no correction), so a dropped frame loses no control.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from hil_bench.controllers.law import AxisMap, LawParams, LawStart, PairedLaw
from hil_bench.controllers.pairing import AxisPairing
from hil_bench.errors import ConfigError
from hil_bench.types import JacobianRows, PixelXY, Vector3

__all__ = ["LinearAdrcLaw", "LinearAdrcParams"]


@dataclass(frozen=True)
class LinearAdrcParams(LawParams):
    """Gao's two tuning knobs, the model gain and the saturation."""

    omega_c_rad_s: float = 1.0
    """the closed-loop bandwidth, rad/s (settling about 4 / omega_c)."""
    k_eso: float = 5.0
    """the observer bandwidth over the closed-loop one (3-10 by Gao's rule)."""
    b0_px_per_mm: float = 0.0
    """the model gain, px/mm; 0: the probe's measured gain (0.9 without a probe)."""
    u_max_mm_s: float = 300.0

    def __post_init__(self) -> None:
        self._check(
            omega_c_rad_s=(0.0, 1000.0, False),
            k_eso=(0.0, 100.0, False),
            b0_px_per_mm=(0.0, 1000.0, True),
            u_max_mm_s=(0.0, 5000.0, False),
        )


class _AxisLadrc:
    __slots__ = ("b0", "beta1", "beta2", "h", "omega_c", "started", "u", "u_max", "z1", "z2")

    def __init__(self, params: LinearAdrcParams, b0: float, h: float) -> None:
        omega_o = params.k_eso * params.omega_c_rad_s
        if omega_o * h >= 1.0:
            raise ConfigError(
                f"controller.ladrc: the observer bandwidth k_eso * omega_c = {omega_o:g} "
                f"rad/s is too fast for the period {h:g} s (the Euler ESO needs "
                f"omega_o * h < 1)"
            )
        self.b0, self.h = b0, h
        self.omega_c = params.omega_c_rad_s
        self.beta1, self.beta2 = 2.0 * omega_o, omega_o * omega_o
        self.u_max = params.u_max_mm_s
        self.z1 = self.z2 = self.u = 0.0
        self.started = False

    def predict(self, h: float) -> None:
        """One period with no measurement: the ESO runs on its model with the applied u."""
        if self.started:
            self.z1 += h * (self.z2 + self.b0 * self.u)

    def step(self, r: float, y: float, dt_s: float) -> float:
        if not self.started:
            self.z1, self.z2, self.started = y, 0.0, True
        else:
            e = self.z1 - y
            self.z1 += dt_s * (self.z2 - self.beta1 * e + self.b0 * self.u)
            self.z2 += dt_s * (-self.beta2 * e)
        u = (self.omega_c * (r - self.z1) - self.z2) / self.b0
        self.u = max(-self.u_max, min(self.u_max, u))
        return self.u


class LinearAdrcLaw(PairedLaw):
    """Two first-order linear ADRCs through the axis map."""

    kind: ClassVar[str] = "ladrc"
    estimates_disturbance: ClassVar[bool] = True

    def __init__(self, params: LinearAdrcParams) -> None:
        self.params = params
        self.axis_map: AxisMap = AxisPairing()
        self.period_s = 0.02
        self.b0 = (0.9, 0.9)
        self._x = self._y = _AxisLadrc(params, 0.9, 0.0)  # (the period comes with start)

    def start(self, start: LawStart) -> None:
        self.axis_map = start.axis_map
        self.period_s = h = start.period_s
        given = self.params.b0_px_per_mm
        if given > 0.0:
            self.b0 = (given, given)
        elif start.gains_px_per_mm is not None:
            self.b0 = start.gains_px_per_mm
        else:
            self.b0 = (0.9, 0.9)
        self._x = _AxisLadrc(self.params, self.b0[0], h)
        self._y = _AxisLadrc(self.params, self.b0[1], h)

    def step(
        self,
        target_px: PixelXY,
        hand_px: PixelXY,
        robot_hand_mm: Vector3 | None = None,
        true_jacobian: JacobianRows | None = None,
    ) -> Vector3:
        u_x = self._x.step(target_px[0], hand_px[0], self.period_s)
        u_y = self._y.step(target_px[1], hand_px[1], self.period_s)
        return self.axis_map.to_robot_velocity_mm_s(u_x, u_y)

    def hold(self, applied_mm_s: Vector3) -> None:
        # the period just ended ran the last control: the ESO predicts over it (there is
        # no measurement to correct with); the held command runs over the next one
        self._x.predict(self.period_s)
        self._y.predict(self.period_s)
        self._x.u, self._y.u = self.axis_map.to_controller_mm_s(applied_mm_s)

    @property
    def controls_mm_s(self) -> tuple[float, float]:
        return self._x.u, self._y.u

    @property
    def model_gains_px_per_mm(self) -> tuple[float, float]:
        return self.b0

    @property
    def limits_mm_s(self) -> tuple[float, float]:
        return self.params.u_max_mm_s, self.params.u_max_mm_s

    def estimates(self) -> dict[str, float]:
        return {
            "eso_z1_x_px": self._x.z1,
            "eso_z1_y_px": self._y.z1,
            "eso_z2_x_px_s": self._x.z2,
            "eso_z2_y_px_s": self._y.z2,
        }

    def describe(self) -> dict[str, Any]:
        return {"kind": self.kind, "params": self.params.to_dict(), "b0_px_per_mm": self.b0}
