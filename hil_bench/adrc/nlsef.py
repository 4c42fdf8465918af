"""Nonlinear state-error feedback (NLSEF) of eq. (16) and the control laws (13)/(30).

* :class:`NLSEF` is eq. (16): ``u0 = sum_i k_i * fal(e_i, alpha, delta)`` with
  ``e_i = x_i - z_i`` the errors between the TD's outputs and the ESO's
  estimates. The eye-hand controller uses only its first term (eq. 30).
* :func:`disturbance_rejection` is the second line of eq. (30),
  ``u = (u0 - z_ext) / b0``: it cancels the estimated total disturbance and
  divides by the input-gain guess ``b0`` (``J_hat``). Eq. (13) is the same law
  with ``u0`` already divided by ``b0``.
* :func:`saturate` clamps a control to ``[-limit, limit]``.
"""

from __future__ import annotations

from collections.abc import Sequence

from hil_bench.adrc.fal import Fal
from hil_bench.adrc.validation import check_positive
from hil_bench.errors import ParameterError


class NLSEF:
    """Eq. (16): ``u0 = sum_i gains[i] * fal(errors[i], alpha, delta)``.

    Args:
        gains: ``k_1 .. k_n`` (each > 0); for eq. (30) a single ``k0``.
        alpha: fal exponent in (0, 1).
        delta: fal band half-width (> 0), unit of the errors (px).
    """

    __slots__ = ("_fal", "gains")

    def __init__(self, gains: Sequence[float], alpha: float, delta: float) -> None:
        if not gains:
            raise ParameterError("nlsef_gains", gains, "need at least one gain")
        self.gains = [check_positive(f"nlsef_k{i}", k) for i, k in enumerate(gains)]
        self._fal = Fal(alpha, delta, name_alpha="nlsef_alpha", name_delta="nlsef_delta_px")

    def __call__(self, errors: Sequence[float]) -> float:
        """Return ``u0`` for the errors ``e_1 .. e_n`` (one per gain)."""
        if len(errors) != len(self.gains):
            raise ValueError(f"expected {len(self.gains)} errors, got {len(errors)}")
        fal = self._fal
        return sum(k * fal(e) for k, e in zip(self.gains, errors, strict=True))

    def first(self, e1: float) -> float:
        """The one-term law of eq. (30): ``k0 * fal(e1, alpha, delta)``."""
        return self.gains[0] * self._fal(e1)


def disturbance_rejection(u0: float, z_ext: float, b0: float) -> float:
    """Eq. (30): ``(u0 - z_ext) / b0`` — cancel the estimated disturbance ``z_ext``."""
    return (u0 - z_ext) / b0


def saturate(u: float, limit: float | None) -> float:
    """Clamp ``u`` to ``[-limit, limit]``; ``None`` means no limit."""
    if limit is None:
        return u
    if u > limit:
        return limit
    if u < -limit:
        return -limit
    return u
