"""Nonlinear tracking differentiators (TD), discretised by forward Euler at period ``h``.

* :class:`FirstOrderTD` is eq. (27): ``x1' = -r * fal(x1 - v, alpha0, delta0)``;
  ``x1`` tracks the input ``v`` along a transient that ``r`` shapes and
  ``x2 = x1'`` is its rate.
* :class:`SecondOrderTD` is eq. (3): ``x1' = x2``,
  ``x2' = -r * (fal(x1 - v, alpha, delta) + beta * fal(x2, alpha, delta) / r**alpha)``;
  ``x1`` tracks ``v`` and ``x2`` its derivative.

Units: ``v`` and ``x1`` share a unit (pixels in this project); ``x2`` is that unit
per second; ``h`` is in seconds. Both classes are pure: no clock, no I/O.
"""

from __future__ import annotations

from hil_bench.adrc.fal import Fal
from hil_bench.adrc.validation import check_finite, check_positive


class FirstOrderTD:
    """Eq. (27), one axis. ``step(v)`` advances one period and returns the new ``x1``.

    Args:
        r: speed factor (> 0), unit ``px**(1 - alpha)/s``.
        alpha: fal exponent in (0, 1).
        delta: fal linear band half-width (> 0), px.
        h: sampling period (> 0), s.
        x1: initial output, px.
    """

    __slots__ = ("_fal", "h", "r", "x1", "x2")

    def __init__(self, r: float, alpha: float, delta: float, h: float, x1: float = 0.0) -> None:
        self.r = check_positive("td_r", r)
        self._fal = Fal(alpha, delta, name_alpha="td_alpha", name_delta="td_delta_px")
        self.h = check_positive("h", h)
        self.x1 = check_finite("x1", x1)
        #: the rate ``x1'`` (px/s) used by the last step
        self.x2 = 0.0

    def reset(self, x1: float) -> None:
        """Put the output at ``x1`` (px) with zero rate."""
        self.x1 = float(x1)
        self.x2 = 0.0

    def step(self, v: float) -> float:
        """Advance one period towards input ``v`` (px); return the new ``x1`` (px)."""
        self.x2 = -self.r * self._fal(self.x1 - v)
        self.x1 += self.h * self.x2
        return self.x1


class SecondOrderTD:
    """Eq. (3), one axis. ``step(v)`` advances one period and returns ``(x1, x2)``.

    Args:
        r: speed factor (> 0).
        alpha: fal exponent in (0, 1), used by both fal terms as in eq. (3).
        delta: fal linear band half-width (> 0), same unit as ``v``.
        beta: damping weight of the ``fal(x2)`` term (> 0).
        h: sampling period (> 0), s.
    """

    __slots__ = ("_damping", "_fal", "h", "r", "x1", "x2")

    def __init__(
        self,
        r: float,
        alpha: float,
        delta: float,
        beta: float,
        h: float,
        x1: float = 0.0,
        x2: float = 0.0,
    ) -> None:
        self.r = check_positive("td_r", r)
        self._fal = Fal(alpha, delta, name_alpha="td_alpha", name_delta="td_delta")
        beta = check_positive("td_beta", beta)
        #: ``beta / r**alpha``, the weight of ``fal(x2)`` inside the bracket of eq. (3)
        self._damping = beta / self.r**self._fal.alpha
        self.h = check_positive("h", h)
        self.x1 = check_finite("x1", x1)
        self.x2 = check_finite("x2", x2)

    def reset(self, x1: float, x2: float = 0.0) -> None:
        """Put the state at ``(x1, x2)``."""
        self.x1 = float(x1)
        self.x2 = float(x2)

    def step(self, v: float) -> tuple[float, float]:
        """Advance one period towards input ``v``; return ``(x1, x2)``."""
        fal = self._fal
        x1, x2 = self.x1, self.x2
        accel = -self.r * (fal(x1 - v) + self._damping * fal(x2))
        self.x1 = x1 + self.h * x2
        self.x2 = x2 + self.h * accel
        return self.x1, self.x2
