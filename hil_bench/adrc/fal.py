"""The nonlinear gain function ``fal`` of eq. (4).

``fal(eps, alpha, delta)`` is ``|eps|**alpha * sign(eps)`` outside the band
``|eps| <= delta`` and the straight line ``eps / delta**(1 - alpha)`` inside it.
The paper prints the inner branch as ``|eps| / delta**(1 - alpha)``; we use the
signed ``eps`` so that ``fal`` is odd and satisfies condition (10)
(``e * g(e) > 0`` for ``e != 0``), which the convergence proofs need. Both
branches meet at ``|eps| = delta`` (value ``delta**alpha``), so ``fal`` is
continuous.
"""

from __future__ import annotations

import math

from hil_bench.adrc.validation import check_alpha, check_positive


def fal(eps: float, alpha: float, delta: float) -> float:
    """Eq. (4): the power-law gain with a linear band of half-width ``delta``.

    Args:
        eps: the error (any unit; the result has unit ``eps**alpha``).
        alpha: exponent, ``0 < alpha < 1`` (not checked here: this is the hot
            path; :class:`Fal` checks once when it is built).
        delta: half-width of the linear band, ``> 0``, same unit as ``eps``.
    """
    magnitude = abs(eps)
    if magnitude > delta:
        return math.copysign(magnitude**alpha, eps)
    slope: float = delta ** (alpha - 1.0)
    return eps * slope


class Fal:
    """``fal`` with fixed, validated ``alpha`` and ``delta`` and the band's slope precomputed.

    ``Fal(alpha, delta)(eps) == fal(eps, alpha, delta)``; building it checks the
    parameters (``ParameterError`` names ``name_alpha`` / ``name_delta``).
    """

    __slots__ = ("alpha", "delta", "slope")

    def __init__(
        self,
        alpha: float,
        delta: float,
        *,
        name_alpha: str = "alpha",
        name_delta: str = "delta",
    ) -> None:
        self.alpha = check_alpha(name_alpha, alpha)
        self.delta = check_positive(name_delta, delta)
        #: slope of the linear band, ``delta**(alpha - 1)`` (the small-signal gain)
        self.slope: float = self.delta ** (self.alpha - 1.0)

    def __call__(self, eps: float) -> float:
        magnitude = abs(eps)
        if magnitude > self.delta:
            return math.copysign(magnitude**self.alpha, eps)
        return eps * self.slope

    def __repr__(self) -> str:
        return f"Fal(alpha={self.alpha!r}, delta={self.delta!r})"
