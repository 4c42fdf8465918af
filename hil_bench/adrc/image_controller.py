"""The two-axis image-space controller of eq. (25).

Eq. (25) splits the eye-hand system into two first-order subsystems,
``p_x' = a_x + J_hat_11 u_x`` and ``p_y' = a_y + J_hat_22 u_y``, each run by its
own :class:`~hil_bench.adrc.axis.AxisADRC` with its own parameters. The
controller returns ``(u_x, u_y)`` in mm/s, one control per *image* axis; which
robot axis (and sign) each drives is the scenario's pairing, applied outside.
"""

from __future__ import annotations

from hil_bench.adrc.axis import AxisADRC
from hil_bench.adrc.params import ControllerParams


class ImageSpaceADRC:
    """Two decoupled axis ADRCs (x and y).

    Args:
        params: per-axis parameters.
        h: sampling period, s (> 0).
    """

    __slots__ = ("h", "params", "x", "y")

    def __init__(self, params: ControllerParams, h: float) -> None:
        self.params = params
        self.x = AxisADRC(params.x, h)
        self.y = AxisADRC(params.y, h)
        self.h = self.x.h

    def reset(self, p_px: tuple[float, float] | None = None) -> None:
        """Forget the past; with ``p_px``, start both axes at that hand position."""
        if p_px is None:
            self.x.reset()
            self.y.reset()
        else:
            self.x.reset(p_px[0])
            self.y.reset(p_px[1])

    def step(self, p_ref_px: tuple[float, float], p_px: tuple[float, float]) -> tuple[float, float]:
        """Target ``p_ref_px`` and hand ``p_px`` (px) -> ``(u_x, u_y)`` (mm/s)."""
        return self.x.step(p_ref_px[0], p_px[0]), self.y.step(p_ref_px[1], p_px[1])

    def set_applied(self, u_applied_mm_s: tuple[float, float]) -> None:
        """Record the controls the plant really applied (see :meth:`AxisADRC.set_applied`)."""
        self.x.set_applied(u_applied_mm_s[0])
        self.y.set_applied(u_applied_mm_s[1])
