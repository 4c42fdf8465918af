"""The paper's ADRC (eqs. 25-30) as a :class:`~hil_bench.controllers.law.ControlLaw`.

Two axis ADRCs (TD, ESO, NLSEF) give one control per image axis, mapped onto robot
axes by the start's axis map. With ``j_hat_from_probe`` the probe's measured gains
replace the preset's ``J_hat``.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

from hil_bench.adrc import ControllerParams, ImageSpaceADRC
from hil_bench.controllers.law import AxisMap, LawStart, PairedLaw
from hil_bench.controllers.pairing import AxisPairing
from hil_bench.types import JacobianRows, PixelXY, Vector3

__all__ = ["AdrcLaw"]


class AdrcLaw(PairedLaw):
    """The paper's two-axis ADRC.

    Args:
        params: the two axes' parameters (Tables I-III, or tuned).
        period_s: the sampling period h, s.
        j_hat_from_probe: take ``J_hat`` from the probe's measured gains.
    """

    kind: ClassVar[str] = "adrc"
    estimates_disturbance: ClassVar[bool] = True

    def __init__(
        self, params: ControllerParams, period_s: float, j_hat_from_probe: bool = False
    ) -> None:
        self.params = params
        self.period_s = period_s
        self.j_hat_from_probe = j_hat_from_probe
        self.adrc = ImageSpaceADRC(params, period_s)
        self.axis_map: AxisMap = AxisPairing()
        self._u: tuple[float, float] = (0.0, 0.0)

    def start(self, start: LawStart) -> None:
        self.axis_map = start.axis_map
        if self.j_hat_from_probe and start.gains_px_per_mm is not None:
            gx, gy = start.gains_px_per_mm
            params = self.params
            self.params = dataclasses.replace(
                params,
                x=params.x.replace(j_hat_px_per_mm=gx),
                y=params.y.replace(j_hat_px_per_mm=gy),
            )
            self.adrc = ImageSpaceADRC(self.params, self.period_s)
        self.adrc.reset()  # starts from the hand as the first step sees it
        self._u = (0.0, 0.0)

    def step(
        self,
        target_px: PixelXY,
        hand_px: PixelXY,
        robot_hand_mm: Vector3 | None = None,
        true_jacobian: JacobianRows | None = None,
    ) -> Vector3:
        u_x, u_y = self.adrc.step(target_px, hand_px)
        self._u = (u_x, u_y)
        return self.axis_map.to_robot_velocity_mm_s(u_x, u_y)

    def hold(self, applied_mm_s: Vector3) -> None:
        u = self.axis_map.to_controller_mm_s(applied_mm_s)
        self._u = u
        self.adrc.set_applied(u)

    @property
    def controls_mm_s(self) -> tuple[float, float]:
        return self._u

    @property
    def j_hat(self) -> tuple[float, float]:
        """The two axes' J_hat, px/mm."""
        return self.adrc.x.j_hat, self.adrc.y.j_hat

    @property
    def model_gains_px_per_mm(self) -> tuple[float, float]:
        return self.j_hat

    @property
    def limits_mm_s(self) -> tuple[float | None, float | None]:
        return self.adrc.x.u_max, self.adrc.y.u_max

    def estimates(self) -> dict[str, float]:
        ax, ay = self.adrc.x, self.adrc.y
        return {
            "td_x1_x_px": ax.x1,
            "td_x1_y_px": ay.x1,
            "td_x2_x_px_s": ax.x2,
            "td_x2_y_px_s": ay.x2,
            "eso_z1_x_px": ax.z1,
            "eso_z1_y_px": ay.z1,
            "eso_z2_x_px_s": ax.z2,
            "eso_z2_y_px_s": ay.z2,
        }

    def describe(self) -> dict[str, Any]:
        return {"kind": self.kind, "params": self.params.to_dict()}
