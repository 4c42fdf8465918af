"""The one-axis eye-hand ADRC of eqs. (27)-(30).

Per sample, with target image coordinate ``p*`` and measured hand coordinate
``y`` (both px), :meth:`AxisADRC.step` does, in this order:

1. TD (27): ``x1`` moves one period towards ``p*``;
2. ESO (28): ``z1, z2`` take ``y`` and the control applied over the last period;
3. NLSEF (29)-(30): ``e1 = x1 - z1``, ``u0 = k0 * fal(e1, alpha, delta)``,
   ``u = (u0 - z2) / J_hat``;
4. optional saturation to ``+-u_max_mm_s``; the saturated value is what the ESO
   is fed next time (anti-windup). If the plant clamps the command further,
   tell the axis with :meth:`AxisADRC.set_applied`.

The first call initialises ``x1`` and ``z1`` at the first measurement (and
``z2`` at 0), so the TD arranges the transient from where the hand is, as in
the paper's Figs. 2(c) and 3(c). The axis is pure: ``h`` is given, no clock.
"""

from __future__ import annotations

from hil_bench.adrc.eso import SecondOrderESO
from hil_bench.adrc.nlsef import NLSEF, saturate
from hil_bench.adrc.params import AxisParams
from hil_bench.adrc.td import FirstOrderTD
from hil_bench.adrc.validation import check_finite, check_positive


class AxisADRC:
    """One image axis: TD (27) + ESO (28) + NLSEF law (30).

    Args:
        params: the axis parameters (checked when built).
        h: sampling period, s (> 0).
    """

    __slots__ = ("_started", "eso", "h", "j_hat", "nlsef", "params", "td", "u", "u0", "u_max")

    def __init__(self, params: AxisParams, h: float) -> None:
        self.params = params
        self.h = check_positive("h", h)
        self.td = FirstOrderTD(params.td_r, params.td_alpha, params.td_delta_px, self.h)
        self.eso = SecondOrderESO(
            params.eso_b1,
            params.eso_alpha1,
            params.eso_delta1_px,
            params.eso_b2,
            params.eso_alpha2,
            params.eso_delta2_px,
            params.j_hat_px_per_mm,
            self.h,
        )
        self.nlsef = NLSEF([params.nlsef_k0], params.nlsef_alpha, params.nlsef_delta_px)
        self.j_hat = params.j_hat_px_per_mm
        self.u_max = params.u_max_mm_s
        #: the control applied over the current period, mm/s (fed to the ESO next step)
        self.u = 0.0
        #: the NLSEF output of the last step, px/s
        self.u0 = 0.0
        self._started = False

    def reset(self, y: float | None = None) -> None:
        """Forget the past; with ``y`` (px), start the TD and ESO at ``y`` now."""
        self.u = 0.0
        self.u0 = 0.0
        self._started = False
        if y is not None:
            self._start(check_finite("y", y))

    def _start(self, y: float) -> None:
        self.td.reset(y)
        self.eso.reset(y, 0.0)
        self._started = True

    def step(self, p_ref: float, y: float) -> float:
        """One sample: reference ``p_ref`` and measurement ``y`` (px) -> control (mm/s)."""
        if not self._started:
            self._start(y)
        x1 = self.td.step(p_ref)
        z1, z2 = self.eso.step(y, self.u)
        self.u0 = u0 = self.nlsef.first(x1 - z1)
        u = saturate((u0 - z2) / self.j_hat, self.u_max)
        self.u = u
        return u

    def set_applied(self, u_applied: float) -> None:
        """Record that the plant applied ``u_applied`` (mm/s) instead of the last output."""
        self.u = float(u_applied)

    @property
    def x1(self) -> float:
        """TD output, px."""
        return self.td.x1

    @property
    def x2(self) -> float:
        """TD rate, px/s."""
        return self.td.x2

    @property
    def z1(self) -> float:
        """ESO estimate of the output, px."""
        return self.eso.z1

    @property
    def z2(self) -> float:
        """ESO estimate of the total disturbance ``a`` of eq. (24), px/s."""
        return self.eso.z2
